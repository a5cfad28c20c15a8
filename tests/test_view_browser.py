"""view.html and report.html in a real browser: Debian's Chromium driven by Playwright, the page
opened from disk with every request that is not file:// aborted. No console errors, no network,
a canvas that is not blank, the slider moves the arm (and only the arm, its frame and its
markers), the time shown is a time of trajectory.csv; the sweep report draws its plot and a click
shows a case's command line. `make test` installs Chromium (`make browser`); without one the
tests skip, saying so. PATHFOLLOW_SCREENSHOT=docs/images/view.png saves the README's picture."""

import io
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app

pytestmark = pytest.mark.slow  # a closed-loop run and a browser

runner = CliRunner()
VIEWPORT = {"width": 1400, "height": 800}
#: WebGL without a GPU (SwiftShader), as on a CI machine
ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"]


def chromium() -> str | None:
    """The system Chromium: $PATHFOLLOW_CHROMIUM, else chromium on the PATH (Debian's package)."""
    for candidate in (os.environ.get("PATHFOLLOW_CHROMIUM"), shutil.which("chromium"), shutil.which("chromium-browser")):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright for Python is not installed (make install)")
    path = chromium()
    if path is None:
        pytest.skip("no Chromium: `make browser` installs Debian's chromium (apt); or set PATHFOLLOW_CHROMIUM")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=path, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("view") / "paper-linear"
    res = runner.invoke(app, ["run", "paper-linear", "--out", str(out), "--set", "simulation.t_end=40"])
    assert res.exit_code == 0, res.output
    return out


class Opened:
    """A page opened from disk with the network blocked: its requests and console errors."""

    def __init__(self, browser, path: Path):
        self.context = browser.new_context(viewport=VIEWPORT, offline=True)
        self.page = self.context.new_page()
        self.requests, self.errors = [], []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.route("**/*", self._route)
        self.page.goto(path.resolve().as_uri())
        self.page.wait_for_function("document.body.dataset.ready", timeout=60_000)

    def _route(self, route):
        self.requests.append(route.request.url)
        if route.request.url.startswith("file://"):
            route.continue_()
        else:
            route.abort()

    def shot(self, selector: str) -> np.ndarray:
        from PIL import Image

        self.page.wait_for_timeout(300)  # a WebGL frame after the last restyle
        return np.asarray(Image.open(io.BytesIO(self.page.locator(selector).screenshot())).convert("RGB"), dtype=int)


def differs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b).max(axis=-1) > 40


def grow(mask: np.ndarray, r: int = 3) -> np.ndarray:
    out = mask.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out |= np.roll(np.roll(mask, dy, 0), dx, 1)
    return out


def set_slider(page, index: int) -> None:
    page.evaluate("i => { const s = document.getElementById('slider'); s.value = String(i); "
                  "s.dispatchEvent(new Event('input')); }", index)
    page.wait_for_function("i => document.getElementById('time').dataset.index === String(i)", arg=index)


def test_the_view_renders_offline_and_the_slider_moves_the_arm(browser, run_dir):
    view = Opened(browser, run_dir / "view.html")
    page = view.page
    assert page.evaluate("document.body.dataset.ready") == "1", view.errors
    assert view.errors == []
    assert view.requests == [(run_dir / "view.html").resolve().as_uri()]  # the page itself, nothing else
    assert page.locator("#arm-view canvas").count() > 0
    page.uncheck("#follow")  # the whole scene, fixed axes

    first = view.shot("#arm-view")
    every = "Array.from(document.getElementById('arm-view').data.keys())"
    page.evaluate(f"() => Plotly.restyle(document.getElementById('arm-view'), {{visible: false}}, {every})")
    empty = view.shot("#arm-view")  # the axes and the legend only
    page.evaluate(f"() => Plotly.restyle(document.getElementById('arm-view'), {{visible: true}}, {every})")
    assert differs(first, empty).mean() > 0.01, "the canvas shows no data"  # not blank
    assert np.array_equal(view.shot("#arm-view"), first)
    times = np.genfromtxt(run_dir / "trajectory.csv", delimiter=",", names=True)["t"]
    last = int(page.evaluate("document.getElementById('slider').max"))
    assert last == len(times) - 1
    set_slider(page, last)
    moved = view.shot("#arm-view")
    shown = float(page.evaluate("document.getElementById('time').dataset.t"))
    assert shown == pytest.approx(times[-1], abs=1e-9)
    assert page.inner_text("#time") == f"t = {times[-1]:.2f} s"
    change = differs(first, moved)
    assert change.mean() > 0.002, "moving the slider did not move anything"

    # where it changed is where the arm (its links, the frame, the markers) is, at one time or the other
    page.evaluate("() => { const d = document.getElementById('arm-view'); "
                  "Plotly.restyle(d, {visible: false}, d.dataset.moving.split(',').map(Number)); }")
    without = view.shot("#arm-view")
    arm = grow(differs(first, without) | differs(moved, without))
    assert change[arm].sum() / change.sum() > 0.98
    page.evaluate("() => { const d = document.getElementById('arm-view'); "
                  "Plotly.restyle(d, {visible: true}, d.dataset.moving.split(',').map(Number)); }")

    middle = len(times) // 2
    set_slider(page, middle)
    assert float(page.evaluate("document.getElementById('time').dataset.t")) == pytest.approx(times[middle], abs=1e-9)
    cursor = page.evaluate("document.getElementById('errors').layout.shapes[0].x0")
    assert cursor == pytest.approx(times[middle], abs=1e-9)
    page.check("#follow")  # the box about the end effector
    z = np.genfromtxt(run_dir / "trajectory.csv", delimiter=",", names=True)["z"][middle]
    assert np.mean(page.evaluate("document.getElementById('arm-view').layout.scene.zaxis.range")) == pytest.approx(z, abs=1e-5)
    page.check("#log")
    assert page.evaluate("document.getElementById('errors').layout.yaxis.type") == "log"
    page.click("#reset")
    if os.environ.get("PATHFOLLOW_SCREENSHOT"):
        page.wait_for_timeout(500)
        page.screenshot(path=os.environ["PATHFOLLOW_SCREENSHOT"])
    page.click("#play")
    page.wait_for_function(f"Number(document.getElementById('time').dataset.index) > {middle}", timeout=10_000)
    assert view.errors == [] and len(view.requests) == 1
    view.context.close()


def test_the_sweep_report_renders_its_plot_and_a_click_shows_the_command(browser, tmp_path):
    from pathfollow.scenario import load_scenario, resolve
    from pathfollow.view import write_report

    scenario, label = load_scenario("paper-linear")
    kp, offset = np.repeat([0.02, 0.05, 0.1], 2), np.tile([0.1, 2.5], 3)
    status = np.array(["done", "invalid", "done", "invalid", "stopped", "invalid"], dtype=object)
    table = {"case": np.arange(6), "controller.kp": kp, "initial.offset[0]": offset, "status": status,
             "event": np.where(status == "done", "", "tube"), "reason": np.where(status == "done", "", "a reason"),
             "final_e_2": np.where(status == "invalid", np.nan, [1e-3, 0, 1e-5, 0, 1e-2, 0]), "peak_u1": np.ones(6)}
    path = write_report(tmp_path / "report.html", table, ["controller.kp", "initial.offset[0]"], "paper-linear", [],
                        resolve(scenario, 3, label))
    report = Opened(browser, path)
    page = report.page
    assert page.evaluate("document.body.dataset.ready") == "1" and report.errors == []
    assert report.requests == [path.resolve().as_uri()]
    assert page.evaluate("document.body.dataset.kind") == "heatmap"
    assert page.locator("#plot .hm").count() == 1  # the heatmap is drawn
    assert page.locator("#plot .scatterlayer .point").count() == 4  # the stopped and invalid cases marked
    shot = report.shot("#plot")
    assert shot.std() > 20
    box = page.locator("#plot .nsewdrag").first.bounding_box()
    page.mouse.click(box["x"] + box["width"] * 5 / 6, box["y"] + box["height"] * 3 / 4)  # kp = 0.1, offset 0.1
    page.wait_for_function("document.getElementById('case').value === '4'", timeout=5_000)
    assert page.inner_text("#command") == ("pathfollow run paper-linear --set controller.kp=0.1 "
                                           "--set 'initial.offset=[0.1, 0.1]' --out out/case-4")
    report.context.close()
