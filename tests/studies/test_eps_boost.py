"""The EPS boost-curve optimisation file and the report's EPS section."""
from cosim import resources
from cosim.nms.scenarios import Scenario
from cosim.runner.summary import RunSummary, Status
from cosim.studies import optimize
from cosim.studies.report import eps


def test_the_boost_curve_optimisation_makes_valid_runs_at_both_ends_of_its_bounds():
    opt = optimize.load(str(resources.OPTIMIZATIONS / "eps_boost.toml"))
    assert [p["target"] for p in opt.parameters] == ["steering.K_assist", "steering.T_boost_knee"]
    for env in opt.environments:
        for par in opt.parameters:
            for value in par["bounds"]:
                sc = Scenario.load(env["scenario"], [*opt.base_set, f"{par['target']}={value}"])
                steering = sc.parameters.values["steering"]
                assert steering["steering_model"] == "eps" and steering["boost_curve"] == ""
                assert steering[par["target"].split(".")[1]] == value


def test_the_report_section_puts_the_eps_weaves_beside_the_published_ranges():
    # the two shapes the batch returns: a RunSummary (run_into, the weaves) and a cached result (run)
    weave = RunSummary(status=Status.OK, metrics={"torque_gradient_at_0g_Nm_per_g": 14.2, "torque_at_0g_Nm": 1.41})
    section = {"weaves": {"weave_100-eps_car": ("EPS car, 0.2 Hz", weave)},
               "manoeuvres": [("dlc_80", "EPS car", {"status": "ok", "metrics": {"TOT": 2.91}}),
                              ("dlc_80", "typical car", {"status": "uncontrollable", "metrics": {"TOT": 9.0}})],
               "optima": [{"parameter": "K_assist", "optimum": 0.5}]}
    lines = eps.markdown({"eps": section})
    assert "| EPS car, 0.2 Hz | 14.2 | 1.41 |" in "\n".join(lines)
    assert any(line.startswith("| published | 7-33 | 1-1.6 |") for line in lines)
    assert any("| dlc_80 | EPS car |" in line and "| 2.91 |" in line for line in lines)
    assert any(line.startswith("| dlc_80 | typical car |") and "| 9 |" not in line for line in lines)   # not ok: no costs
    assert eps.markdown({}) == []
    assert eps.html_section({}, None) == ("<h2 id='eps'>Electric power steering (beyond the thesis)</h2>"   # its anchor
                                          "<p>Not computed in this report.</p>")                          # always there
