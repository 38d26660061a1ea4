"""fmus_src/fmu_base.py: when a communication step counts as changed."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "fmus_src"))
from fmu_base import ThinSlave  # noqa: E402


class Stepper:
    def __init__(self, model, h):
        self.h, self.retimed = h, []

    def retime(self, h):
        self.h = h
        self.retimed.append(h)


class Slave(ThinSlave):
    def do_step(self, current_time, step_size):
        return True


def test_a_step_computed_from_nanosecond_times_is_not_a_change_but_a_real_change_is():
    """libcosim passes t_k+1 - t_k: 1 ms give or take 1e-16 s. Taken for a change, every step
    would be discretised anew (the 7 s lane change takes 7 s in libcosim, 135 s that way)."""
    slave = Slave(instance_name="x")
    slave.stepper = None
    times = np.arange(0, 2001) * 1_000_000 * 1e-9 + 1000.0
    jittered = np.diff(times)
    assert len(set(jittered.tolist())) > 1
    for h in jittered:
        stepper = slave.stepper_for(float(h), 1.0, Stepper, None)
    assert stepper.retimed == []
    slave.stepper_for(2e-3, 1.0, Stepper, None)
    slave.stepper_for(2e-3 * (1 + 1e-12), 1.0, Stepper, None)
    assert stepper.retimed == [2e-3]


def test_real_access_by_value_reference_refuses_a_variable_that_is_not_real():
    """fmi2GetReal / fmi2SetReal reach get_real / set_real with the host's value references: a Real
    is read and written as its attribute, an Integer, Boolean or String reference is refused (as
    pythonfmu's own accessors refuse it), never read or written as if it were a Real."""
    import pytest
    slave = Slave(instance_name="x")
    slave.add_parameters({})
    slave.add_inputs({"u": "an input"})
    slave.add_outputs({"y": "an output"})
    slave.add_switch("on", True, "a Boolean")
    slave.add_choice("mode", "a", "a String", ("a", "b"))
    vr = {v.name: vr for vr, v in slave.vars.items()}
    slave.set_real([vr["u"], vr["y"]], [1.5, -2.0])
    assert slave.get_real([vr["y"], vr["u"]]) == [-2.0, 1.5]
    for name in ("on", "mode", "mode_enum"):
        with pytest.raises(TypeError, match=f"valueReference {vr[name]} is not a Real"):
            slave.get_real([vr["u"], vr[name]])
        with pytest.raises(TypeError, match=f"valueReference {vr[name]} is not a Real"):
            slave.set_real([vr[name]], [1.0])
    assert (slave.on, slave.mode, slave.mode_enum) == (True, "a", 0)
