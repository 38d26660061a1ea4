"""The layout: no import cycle anywhere (function-level imports included), every import points
down the layers, and no reference to a file outside this repository."""
import ast
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# lower number = lower layer; a module may import only from its own layer or lower ones
LAYERS = {"nms_models": 0, "cosim.resources": 0, "cosim.interrupt": 0, "cosim.master": 1, "cosim.runner": 2, "cosim.nms": 3,
          "cosim.studies": 4, "cosim.cli": 5, "cosim.__main__": 5}


def modules() -> dict:
    """dotted module name -> path, for cosim and nms_models."""
    out = {}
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
        else:
            continue
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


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
    generic = ("cosim.master", "cosim.interrupt")       # signal handling is no driver business either
    assert master and all(t.startswith(generic) for ts in master.values() for t in ts)


def test_the_import_reader_sees_relative_and_function_level_imports():
    known = {"cosim.master.a", "cosim.nms", "cosim.nms.b", "cosim.studies.c"}
    source = "from ..nms import b\n\ndef f():\n    from ..studies import c\n"
    assert imports_of("cosim.master.a", False, source, known) == {"cosim.nms.b", "cosim.studies.c"}
    assert layer("cosim.master.a") < layer("cosim.nms.b") < layer("cosim.studies.c")


def test_no_reference_to_a_spec_file_outside_the_repository():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    hits = [f for f in files if f.endswith((".py", ".md", ".toml")) and f != "tests/unit/test_layers.py"
            and "SPEC" in (ROOT / f).read_text()]
    assert hits == []
