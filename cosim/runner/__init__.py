"""The tool's policy around one execution of the generic master: the one run flow (flow.py),
its typed summary and status (summary.py), the stop-on-signal callback (stopping.py), output
folders written as a whole (outputs.py), the size limits of a run (limits.py), running an SSP
(ssp_run.py)."""
