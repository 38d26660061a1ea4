"""The HTML report as a reader meets it (cosim/studies/report/render.py): a contents list whose
links land on the sections, every figure with a caption, Table 6's cells coloured by their
agreement with the thesis; rendered by a real browser (Debian's headless chromium, installed by
.ci/run) into a screenshot that is not blank. The report is built from made-up results and the
two figures that need no runs (tyres, internal models), not from the 13-minute cosim report."""
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest

from cosim.studies.claims import Claim
from cosim.studies.report.figures import bode_figures, tyre_figure
from cosim.studies.report.render import AGREEMENT, SECTIONS, render_html

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


class Page(HTMLParser):
    """The ids, the in-page links, the figures (img and caption) and the coloured Table 6 cells."""

    def __init__(self):
        super().__init__()
        self.ids, self.links, self.figures, self.backgrounds = set(), [], [], []
        self._figure = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and a.get("href", "").startswith("#"):
            self.links.append(a["href"][1:])
        if tag == "figure":
            self._figure = {"img": None, "caption": ""}
        if tag == "img" and self._figure is not None:
            self._figure["img"] = a["src"]
        if tag == "figcaption":
            self._figure["in_caption"] = True
        if tag == "td" and "background" in a.get("style", ""):
            self.backgrounds.append(a["style"].split(":")[1])

    def handle_data(self, data):
        if self._figure is not None and self._figure.get("in_caption"):
            self._figure["caption"] += data

    def handle_endtag(self, tag):
        if tag == "figure":
            self.figures.append(self._figure)
            self._figure = None


def small_png(path):
    from cosim.nms.results.plots import pyplot
    plt = pyplot()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1], [0, 1])
    fig.savefig(path, dpi=50)
    plt.close(fig)
    return path


def made_up_report(out):
    for png in ("fig17.png", "optimize_driver/optimum_u_cc.png", "runs/weave_100/weave_loops.png",
                "feel_gradient_vs_pw.png", "optimize_steering_feel/optimum_K_assist.png"):
        small_png(out / png)
    claim = Claim("lk", "6.2", "co-contraction reduces the drift", lambda res: ("holds", ""))
    cells = [("linear", "u_cc", 0.0, "lane_change", "P", 1.05, 1.0),      # within 10 %
             ("linear", "u_cc", 0.0, "lane_change", "MW", 1.5, 1.0),      # outside
             ("linear", "u_cc", 1.0, "lane_change", "P", None, 1.2)]      # Uncontr. in ours
    feel = {"ranges": [("torque_gradient_at_0g_Nm_per_g", 7.0, 33.0, 20.0, 0.614, False, 16.1, True, "Norman")],
            "cars": [("step_steer_80", "response_time_s", 0.51, 0.21)],
            "plots": {"weave_100": out / "runs" / "weave_100" / "weave_loops.png"},
            "gradient_vs_pw": out / "feel_gradient_vs_pw.png",
            "target": [{"environment": "weave", "mood": "feel", "parameter": "K_assist", "optimum": 0.42, "cost": 0.1}]}
    return {"verdicts": [(claim, "holds", "drift 38 / 8 / 0 cm")], "cells": cells,
            "counts": {"compared": 2, "cells": 3, "within_10_percent": 1, "trends_agree": 0, "trends_compared": 0},
            "optima": {"driver": []}, "bode": [tyre_figure(out)] + bode_figures(out),
            "figures": {"Fig. 17: feed-forward step": out / "fig17.png"}, "feel": feel,
            "lane_changes": {"dlc_80": {"metrics": {"cones_struck": 14, "iso3888_1": "fail"}}},
            "wall": 1.0, "computed": 3, "cached": 0}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    (out / "index.html").write_text(render_html(made_up_report(out), out), encoding="utf-8")
    return out


def parsed(text: str) -> Page:
    page = Page()
    page.feed(text)
    return page


def test_the_contents_list_links_every_section_and_every_figure_has_a_caption(report):
    page = parsed((report / "index.html").read_text(encoding="utf-8"))
    assert [anchor for anchor, _ in SECTIONS] == page.links            # the contents list, in order
    assert set(page.links) <= page.ids
    assert len(page.figures) == 8                                      # 5 made-up + tyres + 2 Bode
    for figure in page.figures:
        assert (report / figure["img"]).is_file(), figure
        assert len(figure["caption"].split()) >= 5, figure             # a sentence, not a file name
    assert any("Fig. 27" in f["caption"] and "internal models" in f["caption"] for f in page.figures)


def test_table6_colours_each_of_our_cells_by_its_agreement_with_the_thesis(report):
    page = parsed((report / "index.html").read_text(encoding="utf-8"))
    within, outside, missing = (AGREEMENT[k][0] for k in ("within", "outside", "missing"))
    assert page.backgrounds[-3:] == [within, outside, missing]         # the three cells, after the claim's verdict


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium (.ci/run installs Debian's)")
def test_a_real_browser_renders_the_report_with_its_anchors_into_a_screenshot_that_is_not_blank(report, tmp_path):
    import matplotlib.image
    page_url = (report / "index.html").as_uri()
    browser = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    dom = subprocess.run([*browser, "--dump-dom", page_url], capture_output=True, text=True, timeout=120)
    page = parsed(dom.stdout)                                          # the DOM as the browser built it
    assert [anchor for anchor, _ in SECTIONS] == page.links and set(page.links) <= page.ids, dom.stderr[-2000:]
    shot = tmp_path / "report.png"
    subprocess.run([*browser, f"--screenshot={shot}", "--window-size=1200,1600", page_url],
                   capture_output=True, timeout=120)
    pixels = matplotlib.image.imread(shot)[..., :3]
    assert pixels.shape[:2] == (1600, 1200)
    ink = np.mean(pixels.min(axis=2) < 0.5)                            # dark pixels: text, lines, plots
    colours = len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert 0.005 < ink < 0.5 and colours > 50, (ink, colours)           # text and figures, neither blank nor black
