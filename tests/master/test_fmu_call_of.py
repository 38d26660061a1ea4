"""execution.fmu_call_of: from a thread's frame, the FMU call it is in (instance, FMI function),
as the command line's watchdog asks it of a main thread that hangs in an FMU (cosim/interrupt.py).

Each FMU entry point the master calls (the algorithm's fmi2DoStep, the exchange's generated
fmi2GetReal / fmi2SetReal lines, the sampler's fmi2GetReal, fmpy's calls such as fmi2Terminate)
is replaced by a spy that asks fmu_call_of of its caller's frame, exactly the frame a hanging C
call leaves on top of the main thread's stack, and then makes the real call."""
import sys

from cosim.master import Connection, Execution, FixedStepAlgorithm, Instance, SystemStructure
from cosim.master.execution import fmu_call_of

from trivial_fmus import build

H = 0.01


def spy(real, seen):
    def call(*args):
        seen.append(fmu_call_of(sys._getframe(1)))
        return real(*args)
    return call


def test_every_fmu_call_of_an_execution_is_named_with_its_instance(tmp_path_factory):
    fmus = build(tmp_path_factory.mktemp("trivial_fmus"))
    system = SystemStructure({"ramp": Instance("ramp", fmus["Ramp"], {"slope": 1.0}),
                              "integrator": Instance("integrator", fmus["Integrator"], {"x0": 0.0})},
                             (Connection(("ramp", "y"), ("integrator", "u")),))
    ex = Execution(system, FixedStepAlgorithm(H), H)
    ex.initialize()
    steps, exchange, samples, fmpy_calls = [], [], [], []
    algorithm = ex.algorithm
    algorithm._steppers = [(name, spy(do_step, steps), comp) for name, do_step, comp in algorithm._steppers]
    env = algorithm.exchange.__globals__
    for key in [k for k in env if k[:3] in ("get", "set") and k[3:].isdigit()]:
        env[key] = spy(env[key], exchange)
    io = next(c.cell_contents for c in ex._sample.__closure__ if isinstance(c.cell_contents, list))
    io[:] = [(spy(get, samples), *rest) for get, *rest in io]
    fmu = ex.slaves["integrator"].fmu
    fmu._functions["fmi2Terminate"] = spy(fmu._functions["fmi2Terminate"], fmpy_calls)
    assert fmu_call_of(sys._getframe()) is None                 # here: in no FMU call
    ex.step()
    ex.terminate()
    assert steps == [("ramp", "fmi2DoStep"), ("integrator", "fmi2DoStep")]
    assert exchange == [("ramp", "fmi2GetReal"), ("integrator", "fmi2SetReal")]
    assert samples == [("ramp", "fmi2GetReal"), ("integrator", "fmi2GetReal")]
    assert fmpy_calls == [("integrator", "fmi2Terminate")]
