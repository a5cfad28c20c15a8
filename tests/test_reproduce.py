"""`pathfollow reproduce` and the figures past the paper: every file written, the report's
numbers are the figures' data, and the two extra figures show what they claim."""

import re

import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.paper import beyond_figures

from support import Columns

pytestmark = [pytest.mark.slow, pytest.mark.long]  # the paper's figures: `make test-long` (CI runs it)

runner = CliRunner()


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    res = runner.invoke(app, ["reproduce", "--out", str(out)])
    assert res.exit_code == 0, res.output
    return out


def test_all_eight_figures_with_data(reproduced):
    for n in range(5, 13):
        for ext in ("png", "svg", "csv"):
            f = reproduced / f"fig{n:02d}.{ext}"
            assert f.is_file() and f.stat().st_size > 1000, f
    assert not list(reproduced.glob(".pathfollow-*"))  # no staging folder left
    header = (reproduced / "fig06.csv").read_text().splitlines()[0]
    assert header == "t,e_2_kp0.02,e_2_kp0.05,e_2_kp0.1"
    header = (reproduced / "fig09.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["t", "s_d", "path_x", "path_y", "path_z"] and "z_kp0.1" in header


def test_index_links_the_figures_the_report_and_a_view_per_case(reproduced):
    from pathfollow.paper import FIGURES, GAINS, view_name

    index = (reproduced / "index.html").read_text(encoding="utf-8")
    links = set(re.findall(r'(?:href|src)="([^"]+)"', index))
    views = {view_name(f.parametrisation, kp) for f in FIGURES for kp in GAINS}
    assert views <= links and "report.md" in links and {f"fig{n:02d}.png" for n in range(5, 13)} <= links
    assert all((reproduced / link).is_file() for link in links), sorted(links)
    assert all((reproduced / v).stat().st_size < 4e6 for v in views)


def test_figures_carry_the_papers_captions(reproduced):
    svg = (reproduced / "fig11.svg").read_text()
    assert "Figure 11" in svg and "quadratic time parametrization" in svg
    assert "Distance error" in svg and "0.02" in svg and "0.1" in svg


def test_report_numbers_are_the_figures_data(reproduced):
    report = (reproduced / "report.md").read_text()
    fig06 = np.genfromtxt(reproduced / "fig06.csv", delimiter=",", names=True)
    fig12 = np.genfromtxt(reproduced / "fig12.csv", delimiter=",", names=True)
    linear = report[report.index("## Linear"): report.index("## Quadratic")]
    section = linear[linear.index("### K_p = 0.05"):]
    row = re.search(r"\| e₂ \| ([^|]+) m \| ([^|]+) m \| ([^|]+) m \|", section)
    i50 = int(np.argmin(np.abs(fig06["t"] - 50)))
    assert float(row.group(1)) == pytest.approx(fig06["e_2_kp005"][i50], rel=1e-3)
    quad = report[report.index("## Quadratic"):]
    row = re.search(r"\| e_s \| ([^|]+) m \| ([^|]+) m \| ([^|]+) m \|", quad[quad.index("### K_p = 0.1"):])
    assert float(row.group(3)) == pytest.approx(fig12["e_s_kp01"][-1], rel=1e-3)
    assert "**no**" not in report  # every claim of the paper holds on the data
    assert "p(0) = r(0) + 0.1 N(0) + 0.1 B(0)" in report and "min q₂" in report


def test_beyond_figures_show_what_they_claim(tmp_path):
    runs = beyond_figures(tmp_path)
    for stem in ("fig_singularity", "fig_erratum"):
        for ext in ("png", "svg", "csv"):
            assert (tmp_path / f"{stem}.{ext}").is_file()
    paper, consistent = Columns(runs["paper"]), Columns(runs["consistent"])
    # the paper's form stops at the path; the consistent form crosses it and converges to q2d = -0.05
    assert paper.status == "stopped" and paper.event == "paper_singular"
    assert abs(paper["q2"][-1]) == pytest.approx(1e-3, rel=1e-6)
    assert consistent.status == "done" and consistent["q2"].min() < -0.04
    assert abs(consistent.final("q2") + 0.05) < 1e-4 and abs(consistent.final("e_2")) < 1e-4
    assert np.max(np.abs(consistent["det_P"])) > 1e3 and np.max(np.abs(consistent["det_Pbar"])) < 1.1
    # the printed (41) as the model of the physical plant leaves an error the matched model does not
    matched, printed = Columns(runs["matched"]), Columns(runs["mismatched"])
    late = matched.t > 40
    for k in ("e_2", "e_3"):
        assert np.max(np.abs(printed[k][late])) > 100 * np.max(np.abs(matched[k][late])), k
        assert np.max(np.abs(printed[k][late])) > 1e-4
    assert np.max(np.abs(printed["u3"] - matched["u3"])) > 0.1
