"""Scenario files written into tmp_path, read without the command line."""
import pytest

from cosim.master import UserError
from cosim.nms.scenarios import Scenario

HEAD = '[scenario]\nname = "t"\ndescription = "a test"\nthesis = "none"\nduration = {duration!r}\n'


@pytest.fixture
def scenario_file(tmp_path):
    """scenario_file(text, duration=1.0, top="") -> the path of a TOML file holding top (keys
    outside any table), a [scenario] head with that duration, then text (head=False: no head)."""
    def write(text: str = "", name: str = "t.toml", head: bool = True, duration: float = 1.0, top: str = ""):
        path = tmp_path / name
        path.write_text(top + (HEAD.format(duration=duration) if head else "") + text, encoding="utf-8")
        return path
    return write


@pytest.fixture
def refused():
    """refused(callable, *args, **kw) -> the UserError it raises (it must raise one)."""
    def call(fn, *args, **kw):
        with pytest.raises(UserError) as info:
            fn(*args, **kw)
        return info.value
    return call


@pytest.fixture
def load_text(scenario_file):
    """load_text(text, overrides=(), duration=1.0, **numerics) -> Scenario.load of that file."""
    def load(text: str = "", overrides=(), duration: float = 1.0, **numerics):
        return Scenario.load(str(scenario_file(text, duration=duration)), overrides, **numerics)
    return load
