"""Record, replay and scenario files: a scenario saved from one session sets the same scene
up on another; a recording made in the demo is a zip that ``fi-demo replay`` serves offline; every bad file
gets one clear line (the real CLI: exit 2; the running demo: a notice, and it goes on)."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import urllib.error
import urllib.request
import zipfile

import numpy as np
import pytest
import viser
from conftest import wait_for
from fake_clock import FakeClock

import robots
from app.replay.player import Player
from app.session import commands as cmd
from app.session import recording_file, scenario_file
from app.session import teach_commands as tc
from app.session.runner import Runner
from app.view.plot_board import HEIGHT, WIDTH, board_image
from app.view.scene import COLORS

BUNDLED = tuple(robots.available())


def _choices():
    return {name: (name, None) for name in BUNDLED}


def test_a_saved_scenario_sets_the_same_scene_up_on_another_session(ur5):
    a = Runner(ur5, robot_choices=_choices())
    b = Runner(robots.load("panda"), robot_choices=_choices())
    try:
        a.submit(cmd.UpdateParams.of(gamma=3e4, lambda_p=7.0, task="position", law="right", modified=False))
        a.submit(cmd.ApplyPreset("elbow singular"))
        a.submit(cmd.SetGhost("fi", False))
        a.submit(cmd.SetJointLock(5, True))
        a.submit(cmd.UpdateObstacle(enabled=True, alpha=2.0, radii=(0.1, 0.2, 0.3)))
        a.submit(cmd.SetJointLimits(enabled=True, gain=3.0))
        a.submit(cmd.SetSpeedLimit(4.0))
        saved = a.advance(20)
        text = scenario_file.dumps(saved)
        data = json.loads(text)
        assert data["format"] == "fi-demo scenario" and data["version"] == 1 and data["robot"] == "ur5"
        b.submit(tc.LoadScenario(text))
        b.settle()
        got = b.advance(1)
        assert got.robot.name == "ur5" and not got.notice.startswith("rejected"), got.notice
        p, q = got.params, saved.params
        for name in ("gamma", "lambda_p", "task", "law", "modified", "joint_speed_limit", "joint_mask"):
            assert getattr(p, name) == getattr(q, name), name
        assert got.ghost_choices == ("dls", "pinv")
        np.testing.assert_allclose(got.arms["main"].q, saved.arms["main"].q, atol=2e-3)  # saved 20 ms on
        assert got.obstacle.enabled and got.obstacle.alpha == 2.0
        np.testing.assert_allclose(got.obstacle.radii, (0.1, 0.2, 0.3))
        np.testing.assert_allclose(got.obstacle.center, saved.obstacle.center)
        assert got.joint_limits.enabled and got.joint_limits.gain == 3.0
        np.testing.assert_allclose(got.target_position, saved.target_position, atol=1e-9)
        assert json.loads(scenario_file.dumps(got))["gains"] == data["gains"]
    finally:
        a.stop()
        b.stop()


def test_a_trajectory_scenario_restarts_the_trajectory(ur5):
    runner = Runner(ur5, robot_choices=_choices())
    try:
        runner.submit(cmd.SetTargetSource("circle"))
        runner.submit(cmd.SetTrajectorySpeed(0.5))
        text = scenario_file.dumps(runner.advance(5))
        runner.submit(cmd.SetTargetSource("drag"))
        runner.submit(tc.LoadScenario(text))
        frame = runner.settle()
        assert frame.target_source == "circle" and frame.trajectory_speed == 0.5
    finally:
        runner.stop()


GOOD = {"format": "fi-demo scenario", "version": 1, "robot": "ur5"}


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"\x89PNG not json", "scenario file: not JSON"),
        (b"[1, 2]", "not an fi-demo scenario"),
        (json.dumps({**GOOD, "version": 2}).encode(), "made by a newer fi-demo (version 2; this one reads up to 1)"),
        (json.dumps({**GOOD, "version": "1"}).encode(), "version = '1' is not a positive integer"),
        (json.dumps({**GOOD, "robot": "r2d2"}).encode(), "robot 'r2d2' is not bundled (bundled: "),
        (json.dumps({**GOOD, "gains": {"gamma": "big"}}).encode(), "gains.gamma = 'big' is not a finite number"),
        (json.dumps({**GOOD, "gains": {"speed_of_light": 3}}).encode(), "gains.speed_of_light = 3 is not a known gain"),
        (json.dumps({**GOOD, "q": [0, "a"]}).encode(), "q = [0, 'a'] is not a list of some finite numbers"),
        (json.dumps({**GOOD, "target": {"position": [0, 0]}}).encode(), "target.position = [0, 0] is not a list of 3"),
        (b" " * (scenario_file.MAX_BYTES + 1), "more than a scenario's 65536"),
    ],
)
def test_bad_scenario_files_are_named_in_one_line(content, message):
    with pytest.raises(scenario_file.ScenarioFileError) as info:
        scenario_file.parse_scenario(content, BUNDLED)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_bad_scenario_in_the_running_demo_is_a_notice_and_changes_nothing(runner):
    runner.submit(cmd.UpdateParams.of(gamma=4321.0))
    runner.advance(1)
    for content in (
        b"nope",
        json.dumps({**GOOD, "gains": {"gamma": -1}}).encode(),
        json.dumps({**GOOD, "q": [1.0]}).encode(),
    ):
        runner.submit(tc.LoadScenario(content))
        frame = runner.settle()
        assert frame.notice.startswith("rejected"), frame.notice
        assert frame.error is None and frame.playing
    assert runner.advance(5).error is None


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--scenario-file", "/nonexistent/s.json"], "cannot read --scenario-file '/nonexistent/s.json'"),
        (["--scenario-file", "BAD", "--scenario", "circle"], "--scenario and --scenario-file exclude each other"),
    ],
)
def test_the_cli_refuses_a_bad_scenario_file_in_one_line(tmp_path, argv, message):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**GOOD, "gains": {"lambda_p": 1e9}}))
    argv = [str(bad) if a == "BAD" else a for a in argv]
    run = subprocess.run(
        [sys.executable, "-m", "app.cli", "--port", "0", *argv], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 2 and run.stderr.startswith("fi-demo: error: ") and run.stderr.count("\n") == 1
    assert message in run.stderr and "Traceback" not in run.stderr
    run = subprocess.run(
        [sys.executable, "-m", "app.cli", "--port", "0", "--scenario-file", str(bad)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2 and "rejected: invalid lambda_p=" in run.stderr and run.stderr.count("\n") == 1


def test_the_demo_starts_from_a_scenario_file(tmp_path, ur5, start_demo):
    runner = Runner(ur5)
    runner.submit(cmd.UpdateParams.of(gamma=777.0, method="dls"))
    runner.submit(cmd.ApplyPreset("wrist singular"))
    path = tmp_path / "s.json"
    path.write_bytes(scenario_file.dumps(runner.advance(1)))
    runner.stop()
    _, demo = start_demo("--robot", "panda", "--scenario-file", str(path))
    frame = demo.runner.frame
    assert frame.robot.name == "ur5" and frame.params.gamma == 777.0 and frame.params.method == "dls"
    np.testing.assert_allclose(frame.arms["main"].q, ur5.presets["wrist singular"], atol=1e-3)


# ---------------------------------------------------------------------------------------------- recordings
@pytest.fixture
def demo(ur5, make_demo):
    return make_demo(ur5, ghosts=("dls", "pinv"))


def _record(demo, seconds: float) -> tuple[str, bytes]:
    """Record ``seconds`` of the scene (on a fake clock), stop, and return the file the browser got."""
    panel = demo.gui.teach.record
    clock = FakeClock(100.0)
    panel.recorder.clock = clock
    sent = []
    demo.server.send_file_download = lambda name, data, save_immediately=False: sent.append((name, data))
    demo.render_once()
    panel.on_record(None)
    assert panel.recorder.recording and panel.gui_stop.visible and not panel.gui_record.visible
    steps = round(seconds / 0.05)
    for _ in range(steps):
        demo.runner.advance(50)
        clock.now += 0.05
        demo.render_once()
    panel.on_stop(None)
    assert not panel.recorder.recording and panel.gui_record.visible
    assert len(sent) == 1
    return sent[0]


def test_a_recording_holds_the_scene_the_plots_and_the_setup(demo):
    name, data = _record(demo, 3.0)
    assert name == "fi-demo-ur5.fidemo.zip"
    rec = recording_file.read_recording(data, BUNDLED)
    assert rec.meta["robot"] == "ur5" and rec.meta["duration_s"] == pytest.approx(3.0, abs=0.06)
    assert rec.meta["version"] == 1 and rec.meta["viser_version"] == viser.__version__
    header = rec.plots_csv.decode().splitlines()[0]
    assert header.startswith("arm,method,t_s,session_t_s,q1_rad")
    assert len(rec.plots_csv.decode().splitlines()) > 3 * 3  # every arm's rows over the run
    assert json.loads(rec.scenario)["robot"] == "ur5"
    # The scene file is viser's: its header says how long it plays and holds the robot's meshes.
    import msgspec
    import zstandard

    inner = zstandard.ZstdDecompressor().decompress(
        rec.scene[8:], max_output_size=int.from_bytes(rec.scene[:8], "little")
    )
    meta_len = int.from_bytes(inner[:8], "little")
    payload = msgspec.msgpack.decode(inner[8 : 8 + meta_len])
    assert payload["durationSeconds"] == pytest.approx(3.0, abs=0.06)
    names = {m[1].get("name") for m in payload["messages"] if isinstance(m[1], dict)}
    assert "/plot_board" in names and any(str(n).startswith("/robot") for n in names)
    assert not demo.gui.teach.record.board.handle.visible  # the plot board is shown only while recording


def test_a_recording_stops_by_itself_after_max_seconds(demo, monkeypatch):
    from app.view import record_panel

    monkeypatch.setattr(record_panel, "MAX_SECONDS", 0.5)
    _, data = _record(demo, 1.0)
    assert recording_file.read_recording(data, BUNDLED).meta["duration_s"] == pytest.approx(0.5, abs=0.06)


def test_the_plot_board_draws_every_arm(demo):
    demo.runner.advance(500)
    demo.render_once()
    image = board_image(demo.runner.frame, COLORS)
    assert image.shape == (2 * HEIGHT + 16, WIDTH, 3)
    for name in ("main", "dls", "pinv"):
        assert np.any(np.all(image == COLORS[name], axis=-1)), name


def test_replay_serves_the_recording_offline_over_http(demo):
    _, data = _record(demo, 1.0)
    rec = recording_file.read_recording(data, BUNDLED)
    player = Player(rec)
    player.start()
    try:
        base = f"http://127.0.0.1:{player.port}"
        page = urllib.request.urlopen(base + "/", timeout=30)
        assert page.geturl() == base + "/?playbackPath=/recording.viser" and b"<html" in page.read().lower()
        assert urllib.request.urlopen(base + "/recording.viser", timeout=30).read() == rec.scene
        assert urllib.request.urlopen(base + "/plots.csv", timeout=30).read() == rec.plots_csv
        for path in ("/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/nothing.js"):
            with pytest.raises(urllib.error.HTTPError, match="404"):
                urllib.request.urlopen(base + path, timeout=30)
    finally:
        player.stop()


def _zip(members: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for name, body in members.items():
            z.writestr(name, body)
    return out.getvalue()


@pytest.fixture(scope="module")
def members():
    scene = (10).to_bytes(8, "little") + b"\x28\xb5\x2f\xfd" + b"rest"
    meta = {"format": "fi-demo recording", "version": 1, "robot": "ur5", "duration_s": 1.0}
    return {"meta.json": json.dumps(meta).encode(), "scene.viser": scene, "plots.csv": b"t\n", "scenario.json": b"{}"}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda m: b"just text", "not an fi-demo recording: not a readable zip archive"),
        (lambda m: _zip(m)[: len(_zip(m)) // 2], "truncated"),
        (lambda m: _zip({k: v for k, v in m.items() if k != "scene.viser"}), "scene.viser missing from the archive"),
        (lambda m: _zip({**m, "meta.json": b"{"}), "meta.json is not JSON"),
        (lambda m: _zip({**m, "meta.json": b'{"format": "x"}'}), "not an fi-demo recording"),
        (lambda m: _zip({**m, "meta.json": json.dumps({**json.loads(m["meta.json"]), "version": 7}).encode()}),
         "made by a newer fi-demo (recording version 7; this one reads up to 1)"),
        (lambda m: _zip({**m, "meta.json": json.dumps({**json.loads(m["meta.json"]), "robot": "hal"}).encode()}),
         "robot 'hal' is not bundled with this fi-demo"),
        (lambda m: _zip({**m, "meta.json": json.dumps({**json.loads(m["meta.json"]), "duration_s": "x"}).encode()}),
         "duration_s 'x' is not a number"),
        (lambda m: _zip({**m, "scene.viser": b"not viser"}), "scene.viser is not a viser scene recording"),
    ],
)  # fmt: skip
def test_bad_recordings_are_named_in_one_line(members, change, message):
    with pytest.raises(recording_file.RecordingFileError) as info:
        recording_file.read_recording(change(members), BUNDLED)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert recording_file.read_recording(_zip(members), BUNDLED).meta["robot"] == "ur5"  # the good one reads


def test_replay_cli_refuses_bad_files_in_one_line_and_serves_a_good_one(tmp_path, members):
    bad = tmp_path / "bad.fidemo.zip"
    bad.write_bytes(_zip(members)[:100])
    for path, message in ((bad, "truncated"), (tmp_path / "none.zip", "cannot read")):
        run = subprocess.run([sys.executable, "-m", "app.cli", "replay", str(path), "--port", "0"],
                             capture_output=True, text=True, timeout=120)  # fmt: skip
        assert run.returncode == 2 and run.stderr.startswith("fi-demo replay: error: ") and message in run.stderr
        assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr
    good = tmp_path / "good.fidemo.zip"
    good.write_bytes(_zip(members))
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "replay", str(good), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        line = proc.stdout.readline()
        assert "fi-demo replay: ur5, 1.0 s; open http://127.0.0.1:" in line, line + proc.stderr.read()
        url = line.split("open ")[1].strip()
        fetched = []

        def served() -> bool:
            try:
                fetched.append(urllib.request.urlopen(url.split("?")[0] + "recording.viser", timeout=10).read())
            except urllib.error.URLError:
                return False
            return True

        assert wait_for(served, timeout=60, every=0.2), "the recording was never served"
        assert fetched[-1] == members["scene.viser"]
    finally:
        proc.terminate()
        assert proc.wait(timeout=30) == 0
