"""Teaching part 2 in a real browser (issue 24): Debian's headless Chromium, driven by Playwright.

The per-method ellipsoids are toggled from their checkbox with the UR5 stretched out of reach (its elbow
singularity): the readout reaches the page (pinv's sphere against the FI's flat ellipsoid) and the 3D view
changes where they are drawn. An atlas is computed from its folder and a click on the board in the 3D view
moves the arm to the cell under the pointer. Then 3 s are recorded from the Record folder, the browser
downloads the recording, and ``fi-demo replay``'s player serves it to a second page, whose viser playback
timeline spans those 3 s. Every action and screenshot has an explicit timeout; every condition is polled
with a deadline; Chromium is required, never skipped.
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
    return start_demo("--ghosts", "pinv")  # one ghost: software WebGL on a shared machine is slow


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def _look(demo, position, look_at) -> None:
    for client in demo.server.get_clients().values():
        with client.atomic():
            client.camera.position = tuple(float(x) for x in position)
            client.camera.look_at = tuple(float(x) for x in look_at)
            client.camera.up_direction = (0.0, 0.0, 1.0)


def _open_folder(page, name: str) -> None:
    page.get_by_text(name, exact=True).first.click(timeout=TIMEOUT)


def test_ellipsoids_at_a_singularity_and_a_click_on_the_atlas(running_demo, tmp_path):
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

            # 1. The ellipsoids, out of reach (the stretched UR5, a position task): on from the page's checkbox.
            runner.submit(cmd.UpdateParams.of(task="position"))
            runner.submit(cmd.SetTargetSource("out of reach and back"))
            assert wait_for(lambda: 2.5 < runner.frame.t < 5.5, 120), runner.frame.t  # stretched: 1.6 s .. 6.2 s
            _open_folder(page, "Ellipsoids")
            page.get_by_label("Per-method ellipsoids").click(timeout=TIMEOUT)

            def singular() -> bool:
                f = runner.frame.ellipsoids
                return f is not None and {"main", "pinv"} <= set(f.arms) and f.arms["main"].sigma_min < 1e-2

            assert wait_for(singular, 60), runner.frame.notice
            runner.submit(cmd.SetPlaying(False))
            assert wait_for(lambda: not runner.frame.playing, 30)
            f = runner.frame.ellipsoids
            fi, pinv = f.arms["main"], f.arms["pinv"]
            assert pinv.produced[0] > 0.99 and fi.produced[0] < 0.1  # pinv: a sphere; the FI: flat
            page.get_by_text("pinv ghost: pinv").first.wait_for(timeout=TIMEOUT)
            page.get_by_text(f"{pinv.joint_gain:.3g}").first.wait_for(timeout=TIMEOUT)
            reach = runner.frame.robot.geometry.reach
            center = fi.center
            _look(demo, center + reach * np.array([0.6, -0.6, 0.35]), center)
            drawn = demo.scene.method_ellipsoids
            assert wait_for(lambda: drawn.method["pinv"].visible and drawn.method["main"].visible, 30)
            page.wait_for_timeout(1500)  # the scene's last updates reach the canvas (not a check)
            on = page.screenshot(path=str(tmp_path / "ellipsoids_on.png"), timeout=TIMEOUT)
            page.get_by_label("Per-method ellipsoids").click(timeout=TIMEOUT)
            assert wait_for(lambda: runner.frame.ellipsoids is None, 30)
            assert wait_for(lambda: not drawn.method["pinv"].visible, 30)
            page.get_by_text("Tick it to draw").first.wait_for(timeout=TIMEOUT)
            page.wait_for_timeout(1500)
            off = page.screenshot(path=str(tmp_path / "ellipsoids_off.png"), timeout=TIMEOUT)
            changed = np.any(np.abs(_pixels(on) - _pixels(off)) > 30, axis=-1)
            assert changed.mean() > 0.005, f"only {changed.mean():.4f} of the pixels changed"

            # 2. The atlas: computed from its folder, then a click on the board moves the arm there.
            runner.submit(cmd.SetPlaying(True))
            runner.submit(cmd.SetTargetSource("drag"))
            _open_folder(page, "Singularity atlas")
            box = page.get_by_label("cells per axis")
            box.fill("32", timeout=TIMEOUT)
            box.press("Tab", timeout=TIMEOUT)
            panel = demo.gui.teach.atlas
            assert wait_for(lambda: panel.gui_cells.value == 32, 30)
            page.get_by_role("button", name="Compute atlas", exact=True).click(timeout=TIMEOUT)
            assert wait_for(lambda: runner.frame.atlas is not None, 60), runner.frame.notice
            atlas = runner.frame.atlas.atlas
            assert atlas.sigma_min.shape == (32, 32) and atlas.joints == (1, 2)
            assert wait_for(lambda: panel.board is not None and panel.board.visible, 30)
            page.get_by_text("Click a cell of the board").first.wait_for(timeout=TIMEOUT)
            pose = panel.pose
            eye = pose.center - 1.6 * pose.side * pose.R_world_board[:, 2]
            _look(demo, eye, pose.center)
            page.wait_for_timeout(1500)
            canvas = page.locator("canvas").first
            frame_box = canvas.bounding_box(timeout=TIMEOUT)
            assert frame_box is not None and frame_box["width"] > 200
            expected = cell_at(pose, atlas.sigma_min.shape, eye, pose.center - eye)
            page.screenshot(path=str(tmp_path / "atlas_board.png"), timeout=TIMEOUT)
            page.mouse.click(frame_box["x"] + frame_box["width"] / 2, frame_box["y"] + frame_box["height"] / 2)
            assert wait_for(lambda: (runner.frame.notice or "").startswith("moved to atlas cell"), 60), (
                runner.frame.notice
            )
            q = runner.frame.arms["main"].q
            iy, ix = atlas.cell_of(q[1], q[2])
            assert abs(iy - expected[0]) <= 2 and abs(ix - expected[1]) <= 2, ((iy, ix), expected)
            np.testing.assert_allclose(q, atlas.configuration(iy, ix), atol=1e-9)

            # 3. Record 3 s, download, replay offline in a second page.
            runner.submit(cmd.SetTargetSource("circle"))
            _open_folder(page, "Record and scenarios")
            record = demo.gui.teach.record
            page.get_by_role("button", name="Record", exact=True).click(timeout=TIMEOUT)
            assert wait_for(lambda: record.recorder.recording, 60)
            assert wait_for(lambda: record.recorder.elapsed() >= 3.0, 60)
            with page.expect_download(timeout=TIMEOUT) as download_info:
                page.get_by_role("button", name="Stop and download", exact=True).click(timeout=TIMEOUT)
            download = download_info.value
            assert download.suggested_filename == "fi-demo-ur5.fidemo.zip"
            path = tmp_path / download.suggested_filename
            download.save_as(str(path))
            recording = read_recording(path.read_bytes(), tuple(robots.available()))
            duration = recording.meta["duration_s"]
            assert 3.0 <= duration < 30.0
            player = Player(recording)
            player.start()
            try:
                fetched = []
                replay = browser.new_page(viewport={"width": 1280, "height": 720})
                replay.on("response", lambda r: fetched.append((r.url, r.status)))
                replay.goto(player.url("127.0.0.1"), timeout=TIMEOUT)
                slider = replay.get_by_role("slider").first
                slider.wait_for(timeout=TIMEOUT)
                assert float(slider.get_attribute("aria-valuemax", timeout=TIMEOUT)) == pytest.approx(
                    duration, abs=0.01
                )
                assert any(u.endswith("/recording.viser") and code == 200 for u, code in fetched), fetched
                offline = f"http://127.0.0.1:{player.port}/"
                assert all(u.startswith(offline) for u, _ in fetched if u.startswith("http")), fetched  # nothing else
                assert wait_for(lambda: float(slider.get_attribute("aria-valuenow", timeout=TIMEOUT)) > 0.5, 120)
                replay.screenshot(path=str(tmp_path / "replay.png"), timeout=TIMEOUT)
            finally:
                player.stop()
        finally:
            browser.close()
    assert runner.frame.error is None
