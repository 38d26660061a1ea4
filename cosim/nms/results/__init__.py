"""What a run gives a steering engineer: metrics and the costs of eq. 22-26 (metrics.py), the
ISO 3888-1 cone strikes (cones.py), plots (plots.py)."""
