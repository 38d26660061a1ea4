"""The NMS driver system on the generic master: its wiring (wiring.py), scenarios as data
(scenario.py: experiment, parameter values, numerics, cost settings), one run end to end
(run.py), metrics and costs, plots, and the monolithic reference of the same equations."""
