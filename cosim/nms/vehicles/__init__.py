"""Your own vehicle FMU in place of VehicleBicycle: the --vehicle mapping (mapping.py), checked
against the FMU's units and axes (units.py), identified as an equivalent bicycle (identify.py) and
set up for a scenario with the driver's beliefs (swapped.py)."""
