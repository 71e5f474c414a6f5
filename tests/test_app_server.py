"""The ``fi-demo`` command line: options, one-line errors, the printed URL and a clean Ctrl-C."""

from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
import threading
import urllib.request
from pathlib import Path

import pytest
from conftest import wait_for
from polling import ctrl_c_reaches_the_child

from app import cli, server

REPO = Path(__file__).resolve().parent.parent


def run_main(argv, capsys):
    code = server.main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_help_says_how_to_share_on_a_network(capsys):
    assert server.main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "--host 0.0.0.0" in text and "127.0.0.1" in text and "ur5" in text and "--scenario" in text


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--robot", "r2d2"], r"unknown robot 'r2d2'.*zebra_zero"),
        (["--urdf", "/no/such/arm.urdf"], r"/no/such/arm\.urdf"),
        (["--ee", "tool0"], r"--ee needs --urdf"),
        (["--scenario", "spiral", "--port", "0"], r"invalid --scenario 'spiral'.*'circle'"),
        (["--ghosts", "pid", "--port", "0"], r"invalid --ghosts 'pid'.*dls, pinv"),
    ],
)
def test_bad_options_give_one_line_and_exit_2(capsys, argv, match):
    code, _, err = run_main(argv, capsys)
    assert code == server.EXIT_USAGE
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fi-demo: error: ") and re.search(match, lines[0]), err
    assert "Traceback" not in err


def test_malformed_urdf_gives_one_line(tmp_path, capsys):
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    code, _, err = run_main(["--urdf", str(bad), "--port", "0"], capsys)
    assert code == server.EXIT_USAGE and len(err.strip().splitlines()) == 1 and "broken.urdf" in err


def test_busy_port_gives_one_line(capsys):
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        port = sock.getsockname()[1]
        code, _, err = run_main(["--port", str(port)], capsys)
    assert code == server.EXIT_USAGE
    assert err.strip() == f"fi-demo: error: port {port} on 127.0.0.1 is already in use (choose another one with --port)"


def test_urls():
    assert server.urls("127.0.0.1", 8080) == ["http://127.0.0.1:8080"]
    shared = server.urls("0.0.0.0", 9000)
    assert shared[0] == "http://127.0.0.1:9000" and shared[1].endswith(":9000") and len(shared) == 2


def test_start_defaults_to_the_ur5_with_both_ghosts_on_localhost():
    args = server.build_parser().parse_args(["--port", "0", "--scenario", "circle"])
    assert args.host == "127.0.0.1"
    srv, demo = server.start(args)
    try:
        assert demo.runner.model.name == server.DEFAULT_ROBOT == "ur5"
        assert demo.runner.frame.ghosts == ("dls", "pinv")
        assert demo.runner.frame.target_source == "circle"
        with urllib.request.urlopen(f"http://127.0.0.1:{srv.get_port()}/", timeout=10) as response:
            assert response.status == 200
    finally:
        demo.stop()
        srv.stop()
    assert not demo.running


def test_cli_lists_robots(capsys):
    assert cli.main(["robots"]) == 0
    assert capsys.readouterr().out.split() == ["zebra_zero", "planar_3r", "ur5", "panda", "puma560"]


def test_command_prints_the_url_and_stops_cleanly_on_ctrl_c():
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "--robot", "planar_3r", "--port", "0", "--ghosts", "none"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=ctrl_c_reaches_the_child,
    )  # fmt: skip
    lines: list[str] = []

    def read():
        for line in proc.stdout:
            lines.append(line)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()

    def served_url() -> str | None:
        for line in list(lines):
            match = re.search(r"planar_3r running, open (http://127\.0\.0\.1:\d+)", line)
            if match:
                return match.group(1)
        return None

    try:
        wait_for(lambda: served_url() is not None or proc.poll() is not None, timeout=60, every=0.05)
        url = served_url()
        assert url is not None, "".join(lines) + proc.stderr.read() if proc.poll() is not None else "".join(lines)
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(5)
    assert "fi-demo: stopped" in "".join(lines)
    # Only our lines: viser's own banner shows the URL before the demo is built (a page opened then met a
    # half-built demo), so every line is ours.
    assert all(line.startswith("fi-demo: ") for line in lines), lines
    assert "Traceback" not in proc.stderr.read()
