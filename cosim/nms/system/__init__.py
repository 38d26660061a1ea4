"""The NMS system: its wiring (wiring.py), the FMU system of a scenario (build.py), one run
(run.py) with its input calibration (calibrate.py) and controllability watch (watch.py), the
SSP export (ssp_export.py) and the monolithic reference of the same equations (reference.py)."""
