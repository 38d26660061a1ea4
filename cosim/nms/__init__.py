"""The NMS driver system on the generic master, by job:

    scenarios/  scenarios as data: a TOML file (and --set, --step) -> a Scenario built valid
    system/     the wiring, the FMU system of a scenario and its run, the input calibration,
                the controllability watch, the SSP export and the monolithic reference
    vehicles/   your own vehicle FMU: the --vehicle mapping, its units, identification, the swap
    feel/       the ISO steering-feel analyses and the one a scenario names
    results/    what a run gives: metrics and costs, cone strikes, plots
"""
