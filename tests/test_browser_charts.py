"""In a real page (Debian's Chromium at 1280 x 800): a walk through every lesson step, the light robots and every
paper case logs no console error, and every chart the server shows is mounted with a plot area.

Before, each change of a chart's y ticks replaced it by a new component; viser's client applies a batch's
updates after its removals, so hundreds of "Tried to update non-existent component" errors were logged per
lesson step, and a chart mounted in that churn kept a plot area of width 0 (its title one word per line). The
chart's width is uPlot's own, read through viser's E2E hook ``window.__viserTestpoints.uplots``. Everything is
polled with a deadline; every Playwright action and screenshot has an explicit timeout.
"""

from __future__ import annotations

import pytest
from browser_flags import ACTION_TIMEOUT_MS, CHROMIUM, CHROMIUM_ARGS
from conftest import wait_for

from app.session import commands as cmd
from app.session import teach_commands as tc

pytestmark = pytest.mark.browser

CHARTS = """() => Object.values(window.__viserTestpoints?.uplots ?? {}).map(({chart}) => ({
  title: chart.root.querySelector('.u-title')?.textContent ?? '',
  width: chart.width, connected: chart.root.isConnected}))"""
"""Every mounted chart: its title and uPlot's plot width, px."""
LAST_LINE_SEEN = """(text) => {
  const el = [...document.querySelectorAll('em, p, span')].find(e => e.textContent.startsWith(text));
  if (!el) return false;
  const r = el.getBoundingClientRect();
  const hit = document.elementFromPoint(r.left + 4, r.top + r.height / 2);
  return r.bottom <= window.innerHeight && hit !== null && (el.contains(hit) || hit.contains(el));
}"""
"""Whether the element whose text starts with ``text`` is on screen and not clipped or covered at its start."""
LIGHT_ROBOTS = ("planar_3r", "zebra_zero", "puma560", "ur5")
"""Robots of the walk (the Panda's meshes take long to load on a busy machine)."""


def shown_titles(demo):
    """Titles of the charts the server shows now (the plots and the joint-limit margin)."""
    handles = [*demo.gui.plots.handles.values(), demo.gui.joint_limit_controls.gui_plot]
    return {h.title for h in handles if h is not None and h.visible}


def charts_drawn(page, demo):
    """Every chart the server shows is mounted, and every mounted chart has a plot area."""
    mounted = [c for c in page.evaluate(CHARTS) if c["connected"]]
    return shown_titles(demo) <= {c["title"] for c in mounted} and all(c["width"] > 0 for c in mounted)


def walk(demo):
    """(what, commands) for every lesson step, the light robots, every case from the Target dropdown."""
    steps = []
    for lesson in demo.runner.session.teaching.lessons.lessons:
        steps += [(f"lesson {lesson.id} step {k}", (tc.SelectLesson(lesson.id, k), tc.SetUpLessonStep()))
                  for k in range(len(lesson.steps))]  # fmt: skip
    steps += [(f"robot {name}", (cmd.SwitchRobot(name),)) for name in LIGHT_ROBOTS]
    steps += [(f"target {case}", (cmd.SetTargetSource(case),)) for case in ("case1", "case2", "case3", "case4")]
    steps += [("target drag", (cmd.SetTargetSource("drag"),)), ("restore", (cmd.RestoreDefaults(),))]
    return [*steps, ("back to the UR5", (cmd.SwitchRobot("ur5"),))]


def test_a_walk_through_lessons_robots_and_cases_logs_no_error_and_keeps_every_chart_drawn(start_demo, tmp_path):
    from playwright.sync_api import sync_playwright

    url, demo = start_demo("--scenario", "drag")
    errors: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.set_default_timeout(ACTION_TIMEOUT_MS)
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.goto(url, timeout=ACTION_TIMEOUT_MS)
            assert wait_for(lambda: charts_drawn(page, demo), 180, every=0.2), page.evaluate(CHARTS)
            for what, commands in walk(demo):
                ticket = max(demo.runner.submit(c) for c in commands)
                applied = lambda t=ticket: demo.runner.frame.applied >= t and demo.runner.frame.loading is None  # noqa: E731
                assert wait_for(applied, 300, every=0.1), what
                assert wait_for(lambda: charts_drawn(page, demo), 180, every=0.2), (what, page.evaluate(CHARTS))
                assert not errors, (what, len(errors), errors[:3])
            page.screenshot(path=tmp_path / "walk_end.png", timeout=ACTION_TIMEOUT_MS)
            # At 1280 x 800 the status panel shows its last line with a warning, both ghosts and a notice.
            demo.runner.submit(cmd.ApplyPreset("shoulder singular"))
            demo.runner.submit(cmd.UpdateParams.of(gamma=-1.0))  # rejected: the notice is the last line
            # Polled as a whole: the first frames after the switch have no diagnostics (nor warning) yet.
            lines = ("rejected", "Warning", "ghosts (")
            status = demo.gui.gui_status
            assert wait_for(lambda: all(t in status.content for t in lines), 120), status.content
            assert wait_for(lambda: page.evaluate(LAST_LINE_SEEN, "rejected:"), 120, every=0.2)
            page.screenshot(path=tmp_path / "status_last_line.png", timeout=ACTION_TIMEOUT_MS)
        finally:
            browser.close()
    assert not errors, (len(errors), errors[:5])


def test_the_target_ball_shows_at_the_ur5_home_pose(start_demo, tmp_path):
    # The target sits on the end effector: a ball of a fifth of the marker size hid inside the UR5's tool
    # flange (8 bright yellow pixels in the 3D view at 1280 x 800).
    import io

    import numpy as np
    from PIL import Image
    from playwright.sync_api import sync_playwright

    url, _ = start_demo("--scenario", "drag")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.set_default_timeout(ACTION_TIMEOUT_MS)
            page.goto(url, timeout=ACTION_TIMEOUT_MS)
            counts = []

            def yellow() -> bool:  # bright target yellow (255, 212, 59) in the 3D view between the panels
                a = np.asarray(Image.open(io.BytesIO(page.screenshot(timeout=ACTION_TIMEOUT_MS))).convert("RGB"))
                a = a[:, 370:885].astype(int)
                bright = (a[..., 0] > 200) & (a[..., 1] > 160) & (a[..., 1] < 235) & (a[..., 2] < 120)
                counts.append(int(np.sum(bright)))
                return counts[-1] >= 40

            assert wait_for(yellow, 180, every=1.0), counts[-5:]
            page.screenshot(path=tmp_path / "target_ball.png", timeout=ACTION_TIMEOUT_MS)
        finally:
            browser.close()
