"""The layout: no import cycle anywhere (function-level imports included), and every import
points down the layers."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# lower number = lower layer; a module may import only from its own layer or lower ones
LAYERS = {"nms_models": 0, "build_fmus": 1, "cosim.resources": 0, "cosim.interrupt": 0, "cosim.master": 1, "cosim.runner": 2, "cosim.nms": 3,
          "cosim.studies": 4, "cosim.cli": 5, "cosim.__main__": 5}


def modules() -> dict:
    """dotted module name -> path, for cosim, nms_models and build_fmus."""
    out = {"build_fmus": ROOT / "build_fmus.py"}
    for pkg in ("cosim", "nms_models"):
        for path in (ROOT / pkg).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def imports_of(name: str, is_package: bool, source: str, known) -> set:
    """Every module of ours (in known) that module `name` imports, anywhere in its source."""
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        elif isinstance(node, ast.Call) and _dynamic_import(node) is not None:
            base, relative = _dynamic_import(node)
            if relative:
                level = len(base) - len(base.lstrip("."))
                anchor = package.split(".")[:len(package.split(".")) - level + 1]
                base = ".".join(anchor + ([base.lstrip(".")] if base.lstrip(".") else []))
            targets = [base]
        else:
            continue
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def _dynamic_import(node: ast.Call):
    """(module, relative?) of importlib.import_module(...) or __import__(...) with a literal or
    f-string name: an f-string counts as its constant prefix up to the last dot (the package it
    picks from); None for any other call."""
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else None
    if name not in ("import_module", "__import__") or not node.args:
        return None
    arg = node.args[0]
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        text = arg.value
    elif isinstance(arg, ast.JoinedStr):
        prefix = "".join(v.value for v in arg.values[:next((i for i, v in enumerate(arg.values)
                                                              if not isinstance(v, ast.Constant)), len(arg.values))])
        text = prefix.rpartition(".")[0] or prefix
    else:
        return None
    return text, text.startswith(".")


def layer(name: str):
    best = max((k for k in LAYERS if name == k or name.startswith(k + ".")), key=len, default=None)
    return LAYERS.get(best) if best else None


def graph():
    known = modules()
    return {name: imports_of(name, path.name == "__init__.py", path.read_text(), known)
            for name, path in known.items()}


def test_no_import_cycle_anywhere():
    g = graph()
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        for nxt in g[node]:
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"
    for node in g:
        if node not in state:
            visit(node, [node])
    assert cycles == []


def test_imports_only_point_down_the_layers():
    upward = [(a, b) for a, targets in graph().items() for b in targets
              if layer(a) is not None and layer(b) is not None and layer(b) > layer(a)]
    assert upward == []


def test_the_master_knows_nothing_of_drivers_roads_or_studies():
    g = graph()
    master = {m: t for m, t in g.items() if m.startswith("cosim.master")}
    # not even the tool's signal handling: stopping is the caller's step_finished callback
    assert master and all(t.startswith("cosim.master") for ts in master.values() for t in ts)


def test_the_import_reader_sees_relative_and_function_level_imports():
    known = {"cosim.master.a", "cosim.nms", "cosim.nms.b", "cosim.studies.c"}
    source = "from ..nms import b\n\ndef f():\n    from ..studies import c\n"
    assert imports_of("cosim.master.a", False, source, known) == {"cosim.nms.b", "cosim.studies.c"}
    assert layer("cosim.master.a") < layer("cosim.nms.b") < layer("cosim.studies.c")


def test_the_import_reader_sees_importlib_and_dunder_import():
    known = {"cosim.cli", "cosim.studies", "cosim.studies.sweep", "cosim.master", "build_fmus"}
    source = ("import importlib\n"
              "def f(cmd):\n"
              "    importlib.import_module(f'.studies.{cmd}', __package__)\n"
              "    __import__('build_fmus')\n")
    assert imports_of("cosim.cli", False, source, known) == {"cosim.studies", "build_fmus"}
    source = "import importlib\nimportlib.import_module('cosim.studies.sweep')\n"
    assert imports_of("cosim.master.x", False, source, known) == {"cosim.studies.sweep"}


def test_sys_path_is_changed_only_where_a_module_beside_the_packages_is_imported():
    """A module that puts a folder on sys.path can import anything from there, past the layer
    check: only the command line does, for build_fmus.py beside cosim/ (which the graph sees)."""
    changes = {}
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in ("insert", "append", "extend") \
                    and isinstance(node.value, ast.Attribute) and node.value.attr == "path" \
                    and isinstance(node.value.value, ast.Name) and node.value.value.id == "sys":
                changes.setdefault(name, set()).add(node.attr)
    assert set(changes) <= {"cosim.cli", "build_fmus"}, changes
    assert "build_fmus" in graph()["cosim.cli"]
