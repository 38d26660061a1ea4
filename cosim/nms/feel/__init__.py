"""The ISO steering-feel tests: the analyses as pure functions (analyses.py) and the one a
scenario names, on its recorded columns (iso_tests.py)."""
