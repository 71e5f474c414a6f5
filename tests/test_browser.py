"""End to end in a real browser: Debian's Chromium, headless, driven by Playwright.

The page loads, the robot is drawn in the 3D view, the Γ slider and the value box beside it (typed "1e5")
change Γ in the simulation, choosing pinv as the main method shows the FI and DLS ghosts
and no second pinv, one click on "Download CSV" downloads a plain CSV, the status line
stays in view at 1280 x 720 whatever the controls are scrolled to, and screenshots are saved
under the test's output folder (and ``test-output/``).
Chromium is required (CI installs it): a missing browser fails the test, it is never skipped.

Nothing here waits a fixed time: every condition (meshes drawn, a value applied, a client gone) is polled
with a deadline, so a slow or busy machine only makes the test slower.
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import numpy as np
import pytest
from browser_flags import ACTION_TIMEOUT_MS, CHROMIUM, CHROMIUM_ARGS
from conftest import wait_for

from app import server

OUTPUT = Path(__file__).resolve().parent.parent / "test-output"

pytestmark = pytest.mark.browser


def wait_until(predicate, timeout):
    return wait_for(predicate, timeout, every=0.1)


def middle(png: bytes) -> np.ndarray:
    """The 3D view's middle (between the plots docked left and the controls docked right), grey levels."""
    a = image(png)
    return a[:, int(0.3 * a.shape[1]) : int(0.7 * a.shape[1])]


def changed_fraction(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.abs(a - b) > 25))


def settled_screenshot(page, timeout=180.0) -> bytes:
    """A screenshot once two in a row show the same 3D view (drawing has caught up)."""
    shots = [page.screenshot(timeout=ACTION_TIMEOUT_MS)]

    def stable():
        shots.append(page.screenshot(timeout=ACTION_TIMEOUT_MS))
        return changed_fraction(middle(shots[-2]), middle(shots[-1])) < 0.001

    assert wait_until(stable, timeout), "the 3D view never settled"
    return shots[-1]


def image(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)


@pytest.fixture
def running_demo():
    args = server.build_parser().parse_args(["--port", "0", "--scenario", "drag"])
    srv, demo = server.start(args)
    yield f"http://127.0.0.1:{srv.get_port()}", demo
    demo.stop()
    srv.stop()


def labelled_input(page, label: str):
    """The input of the control whose label is exactly ``label`` (viser puts label and input in one row)."""
    row = page.locator("label", has_text=re.compile(f"^{re.escape(label)}$")).first.locator("xpath=../../..")
    return row.locator("input").first


def drag_slider_to(page, label: str, fraction: float) -> None:
    """Drag a log slider (a one-handle multi-slider: mouse only) to ``fraction`` of its track."""
    row = page.locator("label", has_text=re.compile(f"^{re.escape(label)}$")).first.locator("xpath=../../..")
    track = row.locator(".multi-slider-track-container").first
    box = track.bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 2, y)
    page.mouse.down()
    page.mouse.move(box["x"] + fraction * box["width"], y, steps=5)
    page.mouse.up()


def test_page_shows_the_robot_and_the_gamma_slider_drives_the_simulation(running_demo, tmp_path):
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (apt-get install chromium) to run this test")
    from playwright.sync_api import sync_playwright

    url, demo = running_demo
    OUTPUT.mkdir(exist_ok=True)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 720}, accept_downloads=True)
            page.set_default_timeout(ACTION_TIMEOUT_MS)
            page.goto(url)
            page.get_by_text("Filtered Inverse kinematics").first.wait_for(timeout=ACTION_TIMEOUT_MS)
            assert wait_until(lambda: len(demo.server.get_clients()) == 1, 60)
            page.get_by_text("FI composite (eq. 18)").first.wait_for(timeout=ACTION_TIMEOUT_MS)

            # The robot is in the scene: with its meshes (and the ghosts') hidden the 3D view settles to one
            # image; shown again, the view differs from it once the meshes are decoded and drawn.
            views = list(demo.scene.robots.values())
            for view in views:
                view.root.visible = False
            without_robot = settled_screenshot(page)
            for view in views:
                view.root.visible = True
            shots: list[bytes] = []

            def robot_drawn():
                shots.append(page.screenshot(timeout=ACTION_TIMEOUT_MS))
                return changed_fraction(middle(without_robot), middle(shots[-1])) > 0.005

            assert wait_until(robot_drawn, 90), (
                f"only {changed_fraction(middle(without_robot), middle(shots[-1])):.4%} of the 3D view changed"
            )
            with_robot = shots[-1]
            (tmp_path / "demo.png").write_bytes(with_robot)
            (OUTPUT / "browser_demo.png").write_bytes(with_robot)

            # Γ's box shows and takes the value itself; the slider beside it is logarithmic.
            assert demo.runner.frame.params.gamma == pytest.approx(1e4)
            box = labelled_input(page, "Γ =")
            assert box.input_value() == "1e4"
            box.fill("")
            box.press_sequentially("1e5")  # key by key, as a user types ("1e" on the way sends nothing)
            assert wait_until(lambda: demo.runner.frame.params.gamma == pytest.approx(1e5), 60), (
                demo.runner.frame.params.gamma
            )
            assert box.input_value() == "1e5"
            box.press("Tab")  # done typing, as a user leaves the box (a focused box keeps its own text)
            drag_slider_to(page, "Γ [1/(s·m²)]", 1.0)  # the slider's right end: 10^10
            assert wait_until(lambda: demo.runner.frame.params.gamma == pytest.approx(1e10), 60), (
                demo.runner.frame.params.gamma
            )
            assert wait_until(lambda: box.input_value() == "1e10", 60), box.input_value()
            with demo.runner.lock:  # the simulation thread is running: read its arms under its lock
                for arm in ("main", "fi", "dls", "pinv"):
                    assert demo.runner.session.arms.sims[arm].params.gamma == pytest.approx(1e10)
            after = page.screenshot(timeout=ACTION_TIMEOUT_MS)
            (tmp_path / "after_gamma.png").write_bytes(after)
            (OUTPUT / "browser_after_gamma.png").write_bytes(after)

            # pinv as the main method: the FI and DLS ghosts are drawn, never a second pinv.
            labelled_input(page, "Method").click()
            page.get_by_role("option", name="pinv", exact=True).click()
            assert wait_until(lambda: demo.runner.frame.params.method == "pinv", 60)
            assert wait_until(lambda: demo.runner.frame.ghosts == ("fi", "dls"), 60)
            # the plots' legends
            page.get_by_text("FI composite (eq. 18) ghost").first.wait_for(timeout=ACTION_TIMEOUT_MS)
            assert page.get_by_text("pinv ghost").count() == 0
            assert demo.scene.robots["fi"].root.visible and not demo.scene.robots["pinv"].root.visible

            # the status line stays in view at 1280 x 720 with the controls scrolled to the bottom.
            page.get_by_text("Export", exact=True).first.click()  # open the folder
            download_button = page.get_by_role("button", name="Download CSV")
            download_button.scroll_into_view_if_needed()
            status = page.get_by_text(re.compile(r"pinv\s+on ur5 · t = ")).first
            status.wait_for(timeout=ACTION_TIMEOUT_MS)
            where = status.bounding_box()
            assert where is not None and 0 <= where["y"] and where["y"] + where["height"] <= 720, where

            # one click downloads a plain CSV (one header row, time from 0).
            with page.expect_download(timeout=ACTION_TIMEOUT_MS) as download:
                download_button.click()
            text = Path(download.value.path()).read_text()
            rows = list(csv.reader(io.StringIO(text)))
            assert rows[0][:4] == ["arm", "method", "t_s", "session_t_s"] and len(rows) > 10
            assert float(rows[1][2]) == 0.0 and all(len(r) == len(rows[0]) for r in rows)
            assert download.value.suggested_filename == "fi-demo-ur5.csv"

            # A second browser joins and leaves: same shared state, nothing changes for the simulation.
            t_before = demo.runner.frame.t
            second = browser.new_page(viewport={"width": 640, "height": 480})
            second.set_default_timeout(ACTION_TIMEOUT_MS)
            second.goto(url)
            assert wait_until(lambda: len(demo.server.get_clients()) == 2, 60)
            second.close()
            assert wait_until(lambda: len(demo.server.get_clients()) == 1, 60)
            assert demo.runner.frame.t > t_before and demo.runner.frame.playing
            assert demo.runner.frame.params.gamma == pytest.approx(1e10)
            page.close()  # nobody watching: the demo idles
            assert wait_until(lambda: not demo.watched, 60)
        finally:
            browser.close()
    assert demo.runner.frame.error is None
