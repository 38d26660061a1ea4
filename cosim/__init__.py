"""nms-cosim: the NMS driver, steering system and vehicle FMUs co-simulated with fmpy.

Layers, each importing only from those below it:
    cli.py      the command line
    studies/    many runs: cache and executors, sweeps, optimisations, claims, report
    nms/        the NMS system: wiring, scenarios as data, one run, metrics, plots, reference
    master/     a generic FMI 2.0 co-simulation master (knows nothing about drivers)
and below them nms_models/, the physics cores that the FMUs (fmus_src/) bundle.
"""
