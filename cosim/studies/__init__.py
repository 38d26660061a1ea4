"""Studies on top of single runs: the run cache and executors (runs.py), study files (files.py), sweeps, optimisations, the thesis claims and the report."""
