"""Teaching part 2 in a real browser: Debian's headless Chromium, driven by Playwright.

The per-method ellipsoids are toggled from their checkbox with the UR5 stretched out of reach (its elbow
singularity): the readout reaches the page (pinv's sphere against the FI's flat ellipsoid) and the 3D view
changes where they are drawn. An atlas is computed from its folder and a click on the board in the 3D view
moves the arm to the cell under the pointer. Then 3 s are recorded from the Record folder, the browser
downloads the recording, and ``fi-demo replay``'s player serves it to a second page, which fetches it (and
nothing from anywhere else) and shows viser's playback bar (play/pause, time, scrubber, speed).

The simulation is paused while the test works the panel: with software WebGL on a shared machine, a page
whose scene changes 60 times a second answers input only after minutes, an idle one at once (viser draws on
demand). Panel widgets are clicked with DOM click events; the 3D board with a real pointer click. Every
action and screenshot has an explicit timeout; every condition is polled with a deadline; Chromium is
required, never skipped.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from browser_flags import CHROMIUM, CHROMIUM_ARGS
from conftest import wait_for

pytestmark = pytest.mark.browser

TIMEOUT = 180_000
"""ms, every Playwright action and screenshot (generous: the machine may be shared and WebGL is software)."""


@pytest.fixture
def running_demo(start_demo):
    return start_demo("--ghosts", "pinv", "--scenario", "drag")


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def _look(demo, position, look_at) -> None:
    for client in demo.server.get_clients().values():
        with client.atomic():
            client.camera.position = tuple(float(x) for x in position)
            client.camera.look_at = tuple(float(x) for x in look_at)
            client.camera.up_direction = (0.0, 0.0, 1.0)


def _click(locator) -> None:
    """A DOM click on a panel widget (React's handlers run; no wait for the input pipeline)."""
    locator.dispatch_event("click", timeout=TIMEOUT)


def _pause(runner, playing: bool = False) -> None:
    from app.session import commands as cmd

    runner.submit(cmd.SetPlaying(playing))
    assert wait_for(lambda: runner.frame.playing == playing, 60)


def test_ellipsoids_at_a_singularity_a_click_on_the_atlas_and_a_replay(running_demo, tmp_path):
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (apt-get install chromium) to run this test")
    from playwright.sync_api import sync_playwright

    import robots
    from app.replay.player import Player
    from app.session import commands as cmd
    from app.session.recording_file import read_recording
    from app.view.atlas_panel import cell_at

    url, demo = running_demo
    runner = demo.runner
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 720}, accept_downloads=True)
            page.set_default_timeout(TIMEOUT)
            page.goto(url, timeout=TIMEOUT)
            page.get_by_text("Filtered Inverse kinematics").first.wait_for(timeout=TIMEOUT)
            assert wait_for(lambda: len(demo.server.get_clients()) == 1, 60)

            # 1. The ellipsoids, out of reach (the stretched UR5, a position task), on from the page's checkbox.
            runner.submit(cmd.UpdateParams.of(task="position"))
            runner.submit(cmd.SetTargetSource("out of reach and back"))
            start = runner.process_pending().t  # the trajectory starts now
            # Stretched from 1.6 s to 6.2 s into the trajectory.
            assert wait_for(lambda: runner.frame.t - start > 2.5, 300), runner.frame.t - start
            _pause(runner)
            assert runner.frame.t - start < 6.0, runner.frame.t - start
            _click(page.get_by_text("Ellipsoids", exact=True).first)
            _click(page.get_by_label("Per-method ellipsoids"))
            assert wait_for(lambda: runner.frame.ellipsoid_view[0], 60), runner.frame.notice
            runner.submit(cmd.StepOnce(1))  # a new step to analyse

            def singular() -> bool:
                f = runner.frame.ellipsoids
                return f is not None and {"main", "pinv"} <= set(f.arms) and f.arms["main"].sigma_min < 1e-2

            assert wait_for(singular, 60), runner.frame.notice
            f = runner.frame.ellipsoids
            fi, pinv = f.arms["main"], f.arms["pinv"]
            assert pinv.produced[0] > 0.99 and fi.produced[0] < 0.1  # pinv: a sphere; the FI: flat
            page.get_by_text("pinv ghost: pinv").first.wait_for(timeout=TIMEOUT)
            reach = runner.frame.robot.geometry.reach
            _look(demo, fi.center + reach * np.array([0.6, -0.6, 0.35]), fi.center)
            drawn = demo.scene.method_ellipsoids
            assert wait_for(lambda: drawn.method["pinv"].visible and drawn.method["main"].visible, 60)
            page.wait_for_timeout(2000)  # the scene's last updates reach the canvas (not a check)
            on = page.screenshot(path=str(tmp_path / "ellipsoids_on.png"), timeout=TIMEOUT)
            _click(page.get_by_label("Per-method ellipsoids"))
            assert wait_for(lambda: runner.frame.ellipsoids is None and not drawn.method["pinv"].visible, 60)
            page.get_by_text("Tick it to draw").first.wait_for(timeout=TIMEOUT)
            page.wait_for_timeout(2000)
            off = page.screenshot(path=str(tmp_path / "ellipsoids_off.png"), timeout=TIMEOUT)
            changed = np.any(np.abs(_pixels(on) - _pixels(off)) > 30, axis=-1)
            assert changed.mean() > 0.005, f"only {changed.mean():.4f} of the pixels changed"

            # 2. The atlas: computed from its folder, then a click on the board moves the arm there.
            runner.submit(cmd.SetTargetSource("drag"))
            _click(page.get_by_text("Singularity atlas", exact=True).first)
            box = page.get_by_label("cells per axis")
            box.fill("32", timeout=TIMEOUT)
            box.press("Tab", timeout=TIMEOUT)
            panel = demo.gui.teach.atlas
            assert wait_for(lambda: panel.gui_cells.value == 32, 60)
            _click(page.get_by_role("button", name="Compute atlas", exact=True))
            assert wait_for(lambda: runner.frame.atlas is not None, 60), runner.frame.notice
            atlas = runner.frame.atlas.atlas
            assert atlas.sigma_min.shape == (32, 32) and atlas.joints == (1, 2)
            assert wait_for(lambda: panel.board is not None and panel.board.visible, 60)
            page.get_by_text("Click a cell of the board").first.wait_for(timeout=TIMEOUT)
            pose = panel.pose
            eye = pose.center - 1.6 * pose.side * pose.R_world_board[:, 2]
            _look(demo, eye, pose.center)
            page.wait_for_timeout(2000)
            canvas = page.locator("canvas[data-engine]").first  # three.js's (uPlot draws on canvases too)
            size = canvas.bounding_box(timeout=TIMEOUT)
            assert size is not None and size["width"] > 200
            expected = cell_at(pose, atlas.sigma_min.shape, eye, pose.center - eye)
            page.screenshot(path=str(tmp_path / "atlas_board.png"), timeout=TIMEOUT)
            canvas.click(position={"x": size["width"] / 2, "y": size["height"] / 2}, timeout=TIMEOUT)
            moved = lambda: (runner.frame.notice or "").startswith("moved to atlas cell")  # noqa: E731
            assert wait_for(moved, 120), runner.frame.notice
            q = runner.frame.arms["main"].q
            iy, ix = atlas.cell_of(q[1], q[2])
            assert abs(iy - expected[0]) <= 2 and abs(ix - expected[1]) <= 2, ((iy, ix), expected)
            np.testing.assert_allclose(q, atlas.configuration(iy, ix), atol=1e-9)

            # 3. Record 3 s of the arm on a circle, download, replay offline in a second page.
            runner.submit(cmd.SetTargetSource("circle"))
            _click(page.get_by_text("Record and scenarios", exact=True).first)
            record = demo.gui.teach.record
            _click(page.get_by_role("button", name="Record", exact=True))
            assert wait_for(lambda: record.recorder.recording, 60)
            _pause(runner, True)
            assert wait_for(lambda: record.recorder.elapsed() >= 3.0, 60)
            _pause(runner)
            with page.expect_download(timeout=TIMEOUT) as download_info:
                _click(page.get_by_role("button", name="Stop and download", exact=True))
            download = download_info.value
            assert download.suggested_filename == "fi-demo-ur5.fidemo.zip"
            path = tmp_path / download.suggested_filename
            download.save_as(str(path))
            recording = read_recording(path.read_bytes(), tuple(robots.available()))
            duration = recording.meta["duration_s"]
            assert 3.0 <= duration < 60.0
            page.close()  # the live page's renderer leaves the CPU to the replay
            player = Player(recording)
            player.start()
            try:
                fetched = []
                replay = browser.new_page(viewport={"width": 1280, "height": 720})
                replay.on("response", lambda r: fetched.append((r.url, r.status)))
                replay.goto(player.url("127.0.0.1"), timeout=TIMEOUT)
                # viser's playback bar: play/pause, the time box, the timeline scrubber, the speed ("1x").
                # (the speed label is in the DOM from the start, but hidden until its menu opens)
                replay.get_by_text("1x", exact=True).first.wait_for(state="attached", timeout=TIMEOUT)
                time_box = replay.locator("input").first
                time_box.wait_for(timeout=TIMEOUT)
                assert float(time_box.input_value(timeout=TIMEOUT)) >= 0.0
                # It plays: the time advances (it loops over the 3 s recording, so poll for a value past 0.5 s).
                assert wait_for(lambda: float(time_box.input_value(timeout=TIMEOUT)) >= 0.5, 120, every=0.2), (
                    time_box.input_value(timeout=TIMEOUT)
                )
                assert any(u.endswith("/recording.viser") and code == 200 for u, code in fetched), fetched
                offline = f"http://127.0.0.1:{player.port}/"
                assert all(u.startswith(offline) for u, _ in fetched if u.startswith("http")), fetched  # nothing else
                replay.screenshot(path=str(tmp_path / "replay.png"), timeout=TIMEOUT)
            finally:
                player.stop()
        finally:
            browser.close()
    assert runner.frame.error is None
