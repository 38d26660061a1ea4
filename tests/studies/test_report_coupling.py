"""The report shows the coupling error indicator beside each figure run."""
from cosim.studies.report.render import coupling_html


def test_the_indicator_of_each_figure_run_is_a_row():
    found = {"interface_defect": {"driver.T_hand -> steering.T_hand": {"max_abs": 5.6e-4, "of_peak": 9.8e-5},
                                  "vehicle.Y -> driver.veh_Y": {"max_abs": 7.8e-6, "of_peak": 1.8e-6}},
             "energy_residual": {"driver.T_hand x steering.sw_rate": 8.0e-5}}
    page = coupling_html({"coupling": {"dlc_80": found, "broken": None}})
    assert "<td>dlc_80</td><td>driver.T_hand -&gt; steering.T_hand</td><td>9.8e-05</td>" in page
    assert "driver.T_hand x steering.sw_rate 8.0e-05" in page and "broken" not in page
    empty = "<h2 id='coupling'>Coupling error of the figure runs</h2><p>No figure run recorded the coupling indicator.</p>"
    assert coupling_html({"coupling": {}}) == empty and coupling_html({}) == empty     # the contents' anchor stays
