"""SSP 1.0: cosim export writes the run's system as a valid SSP, cosim simulate runs any SSP of
FMI 2.0 co-simulation FMUs on the master, and FMPy's SSP runner, with the recipe of
docs/importing.md, computes what cosim run computes; FMPy's defects as documented there."""
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from cosim.cli import main
from cosim.master import TimeSeries, read_results
from cosim.master import ssp as ssp_module
from cosim.master.model_description import file_digest
from cosim.master.ssp.common import NS, validate
from cosim.nms.system import build as nms_build, wiring
from cosim.nms import scenarios as scenario

from trivial_fmus import build as build_trivial  # noqa: E402

H = 1e-3
DURATION = 2.0
# (scenario, --set): dlc_80, and one with non-default String choices in two FMUs
EXPORTS = {"dlc_80": ("dlc_80", []),
           "pacejka_original": ("dlc_80_pacejka", ["driver.variant=original"])}


def cli(capsys, *args):
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_line_error(code, err, *fragments):
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.fixture(scope="module")
def exported(fmu_dir, tmp_path_factory):
    """name -> SSP written by cosim export (2 s of the scenario)."""
    out = tmp_path_factory.mktemp("ssp")
    paths = {}
    for name, (sc, sets) in EXPORTS.items():
        args = ["export", sc, "--ssp", out / f"{name}.ssp", "--fmus", fmu_dir, "--set", f"scenario.duration={DURATION}"]
        for s in sets:
            args += ["--set", s]
        assert main([str(a) for a in args]) == 0
        paths[name] = out / f"{name}.ssp"
    return paths


FMPY_SCRIPT = '''
import json, os, sys
import numpy as np
from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd
from fmpy.ssp.simulation import simulate_ssp

TYPED = {"Real": float, "Integer": int, "Boolean": lambda text: text in ("true", "1")}


def parameter_set(ssp, convert=TYPED, strings=False):
    """The recipe of docs/importing.md (there with convert = TYPED, strings = False)."""
    ssd, ps = read_ssd(ssp), ParameterSet(name="bindings")

    def add(path, binding):
        for values in binding.parameterValues:
            for p in values.parameters:
                if p.type in convert or strings:
                    ps.parameters.append(Parameter(name=path + (binding.prefix or "") + p.name, type=p.type,
                                                   value=convert.get(p.type, str)(p.value)))
    for comp in ssd.system.elements:              # component bindings, then the system's (they win)
        for binding in comp.parameterBindings:
            add(comp.name + ".", binding)
    for binding in ssd.system.parameterBindings:
        add("", binding)
    return ps


ssp, stop, step, out, mode = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4], sys.argv[5]
convert = {k: (lambda text: text) for k in TYPED} if mode == "as_text" else TYPED
try:
    result = simulate_ssp(ssp, stop_time=stop, step_size=step,
                          parameter_set=None if mode == "none" else parameter_set(ssp, convert, mode == "with_strings"))
    np.save(out, result)
    print(json.dumps({"ok": True}))
except Exception as err:
    print(json.dumps({"ok": False, "error": str(err)}))
sys.stdout.flush()
os._exit(0)          # skip the native exit handlers (the pythonfmu abort at exit, issue 7)
'''


DOCS = Path(__file__).resolve().parents[3] / "docs" / "importing.md"


def docs_recipe() -> str:
    """The FMPy script of docs/importing.md, section SSP, as written there."""
    section = DOCS.read_text().split("\n## SSP\n", 1)[1].split("\n## ", 1)[0]
    blocks = [b.split("```", 1)[0] for b in section.split("```python\n")[1:]]
    return next(b for b in blocks if "simulate_ssp(" in b)


def fmpy_docs_recipe(ssp: Path, stop: float, step: float, out: Path):
    done = subprocess.run([sys.executable, "-c", docs_recipe(), str(ssp), repr(stop), repr(step), str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and out.is_file(), done.stderr


def fmpy_runner(ssp: Path, stop: float, step: float, out: Path, parameters: str = "recipe") -> dict:
    """FMPy's simulate_ssp in a process of its own (it unloads the FMUs' libraries, which a
    pythonfmu FMU does not survive in a process that goes on using it). parameters: 'recipe'
    (docs/importing.md: the SSD's bindings, typed, Strings left out), 'as_text' (the values as
    the SSD's text, Strings left out), 'with_strings' (typed, Strings included) or 'none'."""
    done = subprocess.run([sys.executable, "-c", FMPY_SCRIPT, str(ssp), repr(stop), repr(step), str(out), parameters],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def cosim_run_every_step(fmu_dir, name, sets):
    """What cosim run computes, at every step and in full precision (run.prepare is its set-up)."""
    sc = scenario.read(name)
    scenario.apply_overrides(sc, [f"scenario.duration={DURATION}", *sets])
    scenario.set_numerics(sc, output_interval=H)
    series = TimeSeries()
    execution, _, _ = nms_build.prepare(sc, fmu_dir, observers=[series])
    assert execution.run(until=DURATION).status == "ok"
    return series.table()


# -- cosim export -----------------------------------------------------------------------------
def test_export_writes_a_valid_ssp_of_the_runs_fmus_connections_bindings_and_experiment(exported, fmu_dir):
    from fmpy.ssp.ssd import read_ssd
    ssp = exported["dlc_80"]
    read_ssd(str(ssp), validate=True)                       # fmpy's own check against the SSP 1.0 schema
    with zipfile.ZipFile(ssp) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
        for inst in wiring.INSTANCES:                       # the FMUs of the run, byte for byte
            assert zf.read(f"resources/{wiring.MODEL_OF[inst]}.fmu") == wiring.fmu_path(fmu_dir, inst).read_bytes()
    assert validate(root) == []
    ns = NS
    sets = root.findall(".//ssd:ParameterValues/ssv:ParameterSet", ns)
    assert sets and all(validate(s, "SystemStructureParameterValues.xsd") == [] for s in sets)
    comps = {c.get("name"): c.get("source") for c in root.findall("ssd:System/ssd:Elements/ssd:Component", ns)}
    assert comps == {i: f"resources/{wiring.MODEL_OF[i]}.fmu" for i in wiring.INSTANCES}
    connections = {((c.get("startElement"), c.get("startConnector")), (c.get("endElement"), c.get("endConnector")))
                   for c in root.findall(".//ssd:Connection", ns)}
    assert connections == {(c.source, c.target) for c in wiring.CONNECTIONS}
    assert root.find(".//ssc:LinearTransformation", ns) is None        # the wiring has no factors
    de = root.find("ssd:DefaultExperiment", ns)
    assert (float(de.get("startTime")), float(de.get("stopTime"))) == (0.0, DURATION)
    model = ssp_module.read_ssp(ssp)
    assert (model.experiment.step, model.experiment.output_interval) == (H, 0.01)
    assert model.system.instances["driver"].start_values == {"road": "iso3888_1", "road_enum": 1}


def test_export_binds_each_string_choice_and_its_enumeration_twin(exported):
    values = {n: i.start_values for n, i in ssp_module.read_ssp(exported["pacejka_original"]).system.instances.items()}
    assert values["driver"] == {"variant": "original", "variant_enum": 2, "road": "iso3888_1", "road_enum": 1}
    assert values["vehicle"] == {"tyre_model": "pacejka", "tyre_model_enum": 2}


def test_export_refuses_what_an_ssp_cannot_carry(capsys, tmp_path, fmu_dir):
    (tmp_path / "road.csv").write_text("x,y\n0,0\n100,0\n200,1\n")
    (tmp_path / "csv.toml").write_text('[scenario]\nname = "csv"\ndescription = "d"\nthesis = "t"\n'
                                       'duration = 1.0\nroad = "road.csv"\n')
    code, _, err = cli(capsys, "export", tmp_path / "csv.toml", "--ssp", tmp_path / "x.ssp", "--fmus", fmu_dir)
    one_line_error(code, err, "csv.toml: scenario.road", "cannot travel in an SSP", "fix:")
    assert not (tmp_path / "x.ssp").exists()


# -- cosim simulate on the export ---------------------------------------------------------------
def test_cosim_simulate_of_the_export_reproduces_cosim_run(capsys, exported, fmu_dir, tmp_path):
    ssp = exported["dlc_80"]
    code, _, _ = cli(capsys, "simulate", ssp, "--out", tmp_path / "sim")
    assert code == 0
    code, _, _ = cli(capsys, "run", "dlc_80", "--out", tmp_path / "run", "--fmus", fmu_dir, "--no-plots",
                     "--set", f"scenario.duration={DURATION}")
    assert code == 0
    sim, ref = read_results(tmp_path / "sim" / "results.csv"), read_results(tmp_path / "run" / "results.csv")
    assert list(sim) == list(ref) and len(sim["time"]) == int(DURATION / 0.01) + 1
    worst = {k: float(np.max(np.abs(sim[k] - ref[k]))) for k in ref}
    assert max(worst.values()) <= 1e-9, worst           # measured: 0.0 in every column
    summary = json.loads((tmp_path / "sim" / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["sha256"] == file_digest(ssp)
    assert (summary["stop_time"], summary["step"], summary["steps"]) == (DURATION, H, 2000)


# -- FMPy's SSP runner on the export --------------------------------------------------------------
@pytest.mark.parametrize("name", list(EXPORTS))
def test_fmpys_ssp_runner_on_the_export_computes_what_cosim_run_computes(name, exported, fmu_dir, tmp_path):
    fmpy_docs_recipe(exported[name], DURATION, H, tmp_path / "fmpy.npy")      # the script of docs/importing.md
    fmpy = np.load(tmp_path / "fmpy.npy")
    ours = cosim_run_every_step(fmu_dir, *EXPORTS[name])
    # FMPy's row k is labelled t_k but holds the values after the step to t_k+1, and it takes
    # one step more than asked for (time += h accumulates to 1.9999999999998906 < 2)
    assert len(fmpy) == 2001 and len(ours["time"]) == 2001
    columns = [c for c in fmpy.dtype.names[1:] if c in ours]
    assert len(columns) == len(ours) - 1                    # every output of ours is a connector there
    worst = {c: float(np.max(np.abs(fmpy[c][:2000] - ours[c][1:]))) for c in columns}
    assert max(worst.values()) <= 1e-9, worst            # measured: 0.0 in every column
    assert np.max(np.abs(ours["vehicle.Y"])) > 0.01         # the run went somewhere


# -- a hand-written SSP of trivial FMUs -------------------------------------------------------------
SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="trivial"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="trivial">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding prefix="ramp.">
        <ssd:ParameterValues><ssv:ParameterSet version="1.0" name="system"><ssv:Parameters>
          <ssv:Parameter name="slope"><ssv:Real value="2.0"/></ssv:Parameter>
        </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="ramp" source="resources/Ramp.fmu">
        <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding>
          <ssd:ParameterValues><ssv:ParameterSet version="1.0" name="ramp"><ssv:Parameters>
            <ssv:Parameter name="slope"><ssv:Real value="1.0"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>
        </ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="integrator" source="resources/Integrator.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"/>
          <ssd:Connector name="x" kind="output"/>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding>
          <ssd:ParameterValues><ssv:ParameterSet version="1.0" name="integrator"><ssv:Parameters>
            <ssv:Parameter name="x0"><ssv:Real value="0.5"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>
        </ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="typed" source="resources/Typed.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="bias" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding>
          <ssd:ParameterValues><ssv:ParameterSet version="1.0" name="typed"><ssv:Parameters>
            <ssv:Parameter name="count"><ssv:Integer value="3"/></ssv:Parameter>
            <ssv:Parameter name="flip"><ssv:Boolean value="false"/></ssv:Parameter>
            <ssv:Parameter name="mode"><ssv:String value="double"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>
        </ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="ramp" startConnector="y" endElement="integrator" endConnector="u">
        <ssc:LinearTransformation factor="0.5"/>
      </ssd:Connection>
      <ssd:Connection startElement="typed" startConnector="u" endElement="integrator" endConnector="x"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1.0"/>
</ssd:SystemStructureDescription>
"""
SLOPE, FACTOR, X0, BIAS, C = 2.0, 0.5, 0.5, 0.75, 3 * 2.0   # C: count 3, flip false (+1), mode double (2)
TRIVIAL_STEP = 0.01


@pytest.fixture(scope="module")
def trivial(tmp_path_factory):
    return build_trivial(tmp_path_factory.mktemp("trivial"), ["Ramp", "Integrator", "Typed"])


def write_ssp(path, ssd, fmus, skip=()):
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        for model, fmu in fmus.items():
            if model not in skip:
                zf.write(fmu, f"resources/{model}.fmu")
    return path


def integrator_x(k):
    """x at t_k: Euler with u_j = FACTOR * SLOPE * t_j (Jacobi: the ramp's output at t_j)."""
    return X0 + FACTOR * SLOPE * TRIVIAL_STEP ** 2 * k * (k - 1) / 2


def test_simulate_a_hand_written_ssp_applies_every_binding_type_and_keeps_unconnected_inputs(capsys, trivial,
                                                                                           tmp_path):
    ssp = write_ssp(tmp_path / "trivial.ssp", SSD, trivial)
    code, _, err = cli(capsys, "simulate", ssp, "--step", TRIVIAL_STEP, "--out", tmp_path / "out")
    assert code == 0, err
    r = read_results(tmp_path / "out" / "results.csv")
    assert list(r) == ["time", "ramp.y", "integrator.x", "typed.y"] and len(r["time"]) == 101
    k = np.arange(101)
    np.testing.assert_allclose(r["ramp.y"], SLOPE * k * TRIVIAL_STEP, rtol=1e-9, atol=1e-12)   # system binding wins
    np.testing.assert_allclose(r["integrator.x"], integrator_x(k), rtol=1e-9)
    # typed.u is connected in the SSD from its own side (start = typed.u, end = integrator.x):
    # data flows from the output; typed.bias has no connection and keeps its start value 0.75;
    # at t = 0 the typed FMU saw no input yet, from the first step on the initial outputs count
    expected = np.concatenate([[C * BIAS], C * (integrator_x(k[:-1]) + BIAS)])
    np.testing.assert_allclose(r["typed.y"], expected, rtol=1e-9)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["start_values"]["typed"] == {"count": 3, "flip": False, "mode": "double"}
    assert (summary["stop_time"], summary["step"]) == (1.0, TRIVIAL_STEP)


def test_fmpys_ssp_runner_defects_as_documented(trivial, tmp_path):
    """FMPy 0.3.32 on the same SSP: it ignores the SSD's bindings (the recipe passes them), cannot
    set a String, reads a Boolean given as text as true, ignores the LinearTransformation, wires
    a declared but unconnected input to another input's source, and feeds 0.0 instead of the
    initial outputs into the first step."""
    ssp = write_ssp(tmp_path / "trivial.ssp", SSD, trivial)
    assert fmpy_runner(ssp, 1.0, TRIVIAL_STEP, tmp_path / "none.npy", "none")["ok"]
    alone = np.load(tmp_path / "none.npy")                       # the SSD's bindings are not applied:
    np.testing.assert_allclose(alone["ramp.y"], 1.0 * np.arange(1, len(alone) + 1) * TRIVIAL_STEP)  # slope 1
    got = fmpy_runner(ssp, 1.0, TRIVIAL_STEP, tmp_path / "strings.npy", "with_strings")
    assert not got["ok"] and "Unsupported type: String" in got["error"]
    assert fmpy_runner(ssp, 1.0, TRIVIAL_STEP, tmp_path / "text.npy", "as_text")["ok"]
    assert fmpy_runner(ssp, 1.0, TRIVIAL_STEP, tmp_path / "typed.npy")["ok"]
    text, typed = np.load(tmp_path / "text.npy"), np.load(tmp_path / "typed.npy")
    k = np.arange(len(typed))
    # the recipe passes the system's binding after the component's: slope 2.0; row k holds the
    # values after the step from t_k; the LinearTransformation is not applied (u = y, not 0.5 y)
    np.testing.assert_allclose(typed["ramp.y"], SLOPE * (k + 1) * TRIVIAL_STEP, rtol=1e-9)
    x = X0 + SLOPE * TRIVIAL_STEP ** 2 * k * (k + 1) / 2
    np.testing.assert_allclose(typed["integrator.x"], x, rtol=1e-9)
    c = 3 * 1.0                                                  # mode stays "plain": no String
    u_fed = np.concatenate([[0.0], x[:-1]])                      # 0.0, not x0, into the first step
    # the unconnected, declared input bias is wired to the source of the input declared before
    # it (get_connections keeps the last match in a loop variable): bias = integrator.x as well
    np.testing.assert_allclose(typed["typed.bias"], typed["typed.u"], rtol=0, atol=0)
    np.testing.assert_allclose(typed["typed.y"], c * (u_fed + u_fed), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(text["typed.y"], -typed["typed.y"], rtol=1e-9, atol=1e-12)    # "false" read as true


# -- errors ---------------------------------------------------------------------------------------
def _not_cosimulation(fmu: Path, out: Path) -> Path:
    """A copy of an FMU whose model description offers model exchange only."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"<CoSimulation", b"<ModelExchange").replace(b"</CoSimulation", b"</ModelExchange")
            dst.writestr(item, data)
    return out


ERRORS = {
    "missing file": (None, "file", "SSP file not found"),
    "not a zip": ("not a zip", "file", "not a zip archive"),
    "no ssd": ("no ssd", "SystemStructure.ssd", "missing from the archive"),
    "fmu missing": (("skip", "Typed"), "typed.source", "resources/Typed.fmu is not in the archive"),
    "not co-simulation": ("me", "typed.fmu", "without co-simulation"),
    "unknown connector": (('endConnector="u"', 'endConnector="w"'), "Connections[0] ramp.y -> integrator.w",
                          "has no variable 'w'"),
    "undeclared connector": (('<ssd:Connector name="u" kind="input"/>', ""), "Connections[0] ramp.y -> integrator.u",
                             "integrator declares no connector 'u'"),
    "unknown element": (('endElement="integrator"', 'endElement="integ"'), "Connections[0]", "no element named 'integ'"),
    "binding unknown variable": (('name="count"', 'name="counts"'), "typed.ParameterBindings[0].counts",
                                 "has no variable 'counts'"),
    "binding wrong type": (('<ssv:Integer value="3"/>', '<ssv:Real value="3.0"/>'), "typed.ParameterBindings[0].count",
                           "ssv:Real value for Integer variable 'count'"),
    "system binding unknown element": (('prefix="ramp."', 'prefix="rump."'), "trivial.ParameterBindings[0].rump.slope",
                                       "names no component's variable"),
    "no stop time": (('<ssd:DefaultExperiment startTime="0" stopTime="1.0"/>', ""), "DefaultExperiment.stopTime",
                     "--stop-time"),
}


@pytest.mark.parametrize("case", list(ERRORS))
def test_simulate_refuses_bad_ssps_with_one_line(case, capsys, trivial, tmp_path):
    change, fieldname, fragment = ERRORS[case]
    ssp = tmp_path / "bad.ssp"
    if change == "not a zip":
        ssp.write_text("hello")
    elif change == "no ssd":
        with zipfile.ZipFile(ssp, "w") as zf:
            zf.writestr("other.ssd", SSD)
    elif change == "me":
        fmus = {**trivial, "Typed": _not_cosimulation(trivial["Typed"], tmp_path / "Typed.fmu")}
        write_ssp(ssp, SSD, fmus)
    elif isinstance(change, tuple) and change[0] == "skip":
        write_ssp(ssp, SSD, trivial, skip=change[1:])
    elif change is not None:
        assert change[0] in SSD
        write_ssp(ssp, SSD.replace(change[0], change[1]), trivial)
    code, _, err = cli(capsys, "simulate", ssp, "--step", TRIVIAL_STEP, "--out", tmp_path / "out")
    one_line_error(code, err, str(ssp), fieldname, "fix:", *([fragment] if fragment else []))


def test_simulate_without_a_step_names_the_flag_and_the_annotation(capsys, trivial, tmp_path):
    ssp = write_ssp(tmp_path / "trivial.ssp", SSD, trivial)
    code, _, err = cli(capsys, "simulate", ssp, "--out", tmp_path / "out")
    one_line_error(code, err, "stepSize", "no macro step", "--step")


@pytest.mark.parametrize("args, fragments", [
    (["--stop-time", "1e9"], ("--stop-time", "run too large", "1e+12 macro steps", "--allow-large")),
    (["--step", "1e-9", "--stop-time", "0.5"], ("--stop-time", "below 1e-06 s")),
    (["--stop-time", "1e300", "--allow-large"], ("--stop-time", "cannot be counted")),
])
def test_simulate_refuses_an_absurd_run_before_it_starts(capsys, exported, tmp_path, args, fragments):
    out = tmp_path / "out"
    code, _, err = cli(capsys, "simulate", exported["dlc_80"], "--out", out, *args)
    one_line_error(code, err, *fragments)
    assert not out.exists() or not any(out.iterdir())
