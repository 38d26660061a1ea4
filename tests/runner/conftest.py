"""The runner's tests run on the trivial FMUs of tests/fixtures (no physics of ours)."""
import pytest
from trivial_fmus import build

from cosim.master import Connection, Instance, Port, SystemStructure


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return build(tmp_path_factory.mktemp("trivial_fmus_runner"))


@pytest.fixture
def system(fmus):
    """system(**start values) -> ramp.y -> integrator.u, as in tests/master."""
    def make(slope=2.0, x0=0.5, fail_at=1e9):
        return SystemStructure(
            {"ramp": Instance("ramp", fmus["Ramp"], {"slope": slope}),
             "integrator": Instance("integrator", fmus["Integrator"], {"x0": x0, "fail_at": fail_at},
                                    {"u": Port("u", 1.0, 0.0)})},
            (Connection(("ramp", "y"), ("integrator", "u")),))
    return make
