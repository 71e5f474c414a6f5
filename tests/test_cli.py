"""Bad command lines: each is one line on stderr and exit status 2, before anything starts.

``main`` runs in-process (stderr through capsys) in a daemon thread joined with a deadline, so a
regression to a silent hang (a host viser cannot bind used to leave the process neither serving nor
exiting) fails instead of hanging the suite.
"""

from __future__ import annotations

import os
import re
import threading
import urllib.request
import warnings

import pytest

from app import cli, cli_args, server
from app.paper import reproduce
from tests.ws_client import WsClient

DEADLINE = 60.0  # s; each case takes well under a second, this only catches hangs


def run_with_deadline(main, argv, capsys):
    """``main(argv)`` in a daemon thread; returns (exit code, stdout, stderr); fails on a hang or a warning."""
    outcome = {}

    def run():
        try:
            outcome["code"] = main(argv)
        except BaseException as exc:
            outcome["error"] = exc

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        thread = threading.Thread(target=run, daemon=True)
        thread.start()
        thread.join(DEADLINE)
    assert not thread.is_alive(), f"{argv} neither failed nor returned within {DEADLINE} s"
    assert "error" not in outcome, repr(outcome.get("error"))
    assert not caught, [str(w.message) for w in caught]
    captured = capsys.readouterr()
    return outcome["code"], captured.out, captured.err


def assert_one_line_error(code, err, prefix, match):
    assert code == 2, err
    assert "Traceback" not in err and "Warning" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(prefix), err
    assert re.search(match, lines[0]), lines[0]


def urdf_file(tmp_path, joint_body="", n_joints=1):
    links = "".join(f'<link name="l{i}"/>' for i in range(n_joints + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
        f'<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>{joint_body}</joint>'
        for i in range(1, n_joints + 1)
    )
    path = tmp_path / "arm.urdf"
    path.write_text(f'<robot name="arm">{links}{joints}</robot>', encoding="utf-8")
    return path


HOST_OPTIONS = ["--robot", "planar_3r", "--ghosts", "none"]


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        # 11.5: ports out of range used to end in a traceback
        (["--port", "-1"], r"argument --port: invalid port '-1': expected an integer from 0 to 65535"),
        (["--port", "65536"], r"invalid port '65536'"),
        (["--port", "99999"], r"invalid port '99999'"),
        (["--port", "eighty"], r"invalid port 'eighty'"),
        # 11.5: hosts viser cannot bind used to hang silently; a 300-character one, a traceback in a thread
        ([*HOST_OPTIONS, "--host", "garbage", "--port", "0"], r"invalid --host 'garbage': it does not resolve"),
        ([*HOST_OPTIONS, "--host", "999.1.1.1", "--port", "0"], r"invalid --host '999\.1\.1\.1': it does not resolve"),
        (
            [*HOST_OPTIONS, "--host", "8.8.8.8", "--port", "0"],
            r"invalid --host '8\.8\.8\.8': 8\.8\.8\.8 is not an address of this machine; use 127\.0\.0\.1",
        ),
        ([*HOST_OPTIONS, "--host", "h" * 300], r"invalid host 'h{20}\.\.\.': 300 characters, .* at most 253"),
        # 13.7: an empty host used to bind every interface
        (["--host", ""], r"invalid host '': use 127\.0\.0\.1 .* or 0\.0\.0\.0 to share on every interface"),
        (["--host", "a b"], r"invalid host 'a b': expected a host name or an IP address"),
        # 13.7: an empty robot used to start the UR5
        (["--robot", ""], r"unknown robot '': expected one of the bundled robots zebra_zero, planar_3r, ur5"),
        (["--urdf", ""], r"--urdf '' is empty: expected the path of a \.urdf file"),
        (["--ghosts", ""], r"invalid --ghosts '': expected 'none' or a comma list of fi, dls, pinv"),
        # --allow-origin
        (["--allow-origin", "192.168.1.5:8080"], r"invalid origin '192\.168\.1\.5:8080'"),
        (["--allow-origin", "ftp://example.org"], r"scheme 'ftp' is not http or https"),
        (["--allow-origin", "http://"], r"invalid origin 'http://': no host"),
        (["--allow-origin", "http://example.org/page"], r"it has a path, query or fragment"),
        (["--allow-origin", "http://example.org?x=1"], r"it has a path, query or fragment"),
        (["--allow-origin", "http://me@example.org"], r"it has a user name"),
        (["--allow-origin", "http://example.org:99999"], r"invalid origin 'http://example\.org:99999'"),
        (["--allow-origin", "*"], r"invalid origin '\*': no scheme"),
        # 18.10: origins no browser can send
        (["--allow-origin", "http://*"], r"invalid origin 'http://\*': host '\*' is not a host name or an IP"),
        (["--allow-origin", "http://*.example.org"], r"host '\*\.example\.org' is not a host name"),
        (["--allow-origin", "http://a b:80"], r"invalid origin 'http://a b:80': spaces or control characters"),
        (["--allow-origin", " http://a.example"], r"spaces or control characters"),
        (["--allow-origin", "http://a\x00b"], r"invalid origin 'http://a\\x00b': spaces or control characters"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(capsys, argv, match):
    code, out, err = run_with_deadline(server.main, argv, capsys)
    assert_one_line_error(code, err, "fi-demo: error: ", match)
    assert "running" not in out


@pytest.mark.parametrize(
    ("kind", "match"),
    [
        ("directory", r"cannot load URDF .*: is a directory, expected a \.urdf file"),
        ("fifo", r"is not a regular file \(a named pipe \(FIFO\)\)"),
        ("dev_zero", r"cannot load URDF /dev/zero: is not a regular file \(a character device\)"),
        ("missing", r"no such file"),
    ],
)
def test_urdf_that_is_not_a_file_says_what_it_is(tmp_path, capsys, kind, match):
    path = {"directory": tmp_path, "fifo": tmp_path / "pipe.urdf", "dev_zero": "/dev/zero"}.get(kind)
    if kind == "fifo":
        os.mkfifo(path)
    if kind == "missing":
        path = tmp_path / "nope.urdf"
    code, _, err = run_with_deadline(server.main, ["--urdf", str(path), "--port", "0"], capsys)
    assert_one_line_error(code, err, "fi-demo: error: ", match)


@pytest.mark.parametrize(
    ("joint_body", "n_joints", "match"),
    [
        ('<origin xyz="1e300 0 0"/>', 1, r"joint 'j1' <origin> xyz='1e300 0 0': expected 3 finite .* 1000\] m"),
        ('<origin rpy="inf 0 0"/>', 1, r"joint 'j1' <origin> rpy='inf 0 0'"),
        ("", 3000, r"it has 3000 joints, more than the 256"),
        ("", 65, r"has 65 joints, more than the 64"),
    ],
)
def test_bad_models_are_one_line_without_warnings(tmp_path, capsys, joint_body, n_joints, match):
    """11.7: overflow warnings then a traceback, trimesh warnings, a traceback after 11 s: now one line."""
    path = urdf_file(tmp_path, joint_body, n_joints)
    code, _, err = run_with_deadline(server.main, ["--urdf", str(path), "--port", "0"], capsys)
    assert_one_line_error(code, err, "fi-demo: error: cannot load URDF ", match)


def test_help_documents_the_limits_and_allow_origin(capsys):
    assert server.main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--allow-origin ORIGIN" in text and "http://192.168.1.5:8080" in text and "repeatable" in text
    assert "4 MiB, 256 joints, 64 on the chain" in text and "0-65535" in text
    for command in ("'fi-demo robots'", "'fi-demo reproduce CASE'", "'fi-demo sweep'"):  # every sub-command
        assert command in text, command


def test_allowed_origins_are_normalised_and_passed_to_the_server(monkeypatch):
    seen = []
    real = server.open_server

    def recording_open_server(host, port, allowed_origins, **options):
        seen.append(allowed_origins)
        return real(host, port, allowed_origins, **options)

    monkeypatch.setattr(server, "open_server", recording_open_server)
    argv = [*HOST_OPTIONS, "--port", "0", "--allow-origin", "http://192.168.1.5:8080"]
    args = server.build_parser().parse_args([*argv, "--allow-origin", "HTTPS://Class.Example.org/"])
    assert args.allowed_origins == ["http://192.168.1.5:8080", "https://class.example.org"]
    srv, demo = server.start(args)
    # The guard serves a page from an allowed origin (a foreign one is refused: tests/test_guard.py).
    client = WsClient(srv.get_port(), "https://class.example.org").handshake()
    client.wait_for(lambda message: message.get("type") == "GuiFolderMessage")
    client.close()
    demo.stop()
    srv.stop()
    assert seen == [("http://192.168.1.5:8080", "https://class.example.org")]
    assert server.build_parser().parse_args([]).allowed_origins is None  # start() passes ()


def test_origin_normalises_ipv6_and_keeps_the_port():
    assert cli_args.origin("http://[::1]:8080") == "http://[::1]:8080"
    assert cli_args.origin("https://LOCALHOST") == "https://localhost"


def test_bracketed_ipv6_host_is_taken_as_the_address():
    args = server.build_parser().parse_args([*HOST_OPTIONS, "--host", "[::1]", "--port", "0"])
    assert args.host == "::1"
    srv, demo = server.start(args)
    try:
        assert server.urls(args.host, srv.get_port()) == [f"http://[::1]:{srv.get_port()}"]
        with urllib.request.urlopen(f"http://[::1]:{srv.get_port()}/", timeout=10) as response:
            assert response.status == 200
    finally:
        demo.stop()
        srv.stop()


def test_ports_at_the_ends_of_the_range_are_accepted():
    assert cli_args.port("0") == 0 and cli_args.port("65535") == 65535


# ---------------------------------------------------------------------- fi-demo reproduce --out (11.6, 13.7)
@pytest.mark.parametrize(
    ("out", "match"),
    [
        ("file", r"--out '.*afile' exists and is not a directory"),
        ("under_file", r"--out '.*afile/sub/dir' is under '.*afile', which is not a directory"),
        ("/proc", r"--out '/proc' cannot be written"),
        ("/proc/fi/out", r"--out '/proc/fi/out' cannot be written"),
        ("", r"--out '' is empty: give a directory"),
    ],
)
def test_bad_out_is_one_line_before_any_run(tmp_path, capsys, out, match):
    (tmp_path / "afile").write_text("keep me", encoding="utf-8")
    out = {"file": str(tmp_path / "afile"), "under_file": str(tmp_path / "afile" / "sub" / "dir")}.get(out, out)
    before = sorted(tmp_path.rglob("*"))
    code, stdout, err = run_with_deadline(cli.main, ["reproduce", "all", "--out", out], capsys)
    assert_one_line_error(code, err, "fi-demo reproduce: error: ", match)
    assert stdout == ""  # no run started
    assert sorted(tmp_path.rglob("*")) == before and (tmp_path / "afile").read_text() == "keep me"


def test_an_unwritable_out_leaves_no_directory_behind(tmp_path, capsys, monkeypatch):
    # Running as root, no directory is unwritable; simulate what the probe meets on a read-only mount.
    def read_only(*_args, **_kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(reproduce.tempfile, "TemporaryFile", read_only)
    out = tmp_path / "new" / "deeper"
    code, _, err = run_with_deadline(reproduce.main, ["case4", "--out", str(out)], capsys)
    assert_one_line_error(code, err, "fi-demo reproduce: error: ", r"cannot be written: Permission denied")
    assert list(tmp_path.iterdir()) == []


def test_out_is_created_with_its_parents(tmp_path):
    out = reproduce.prepare_output_dir(str(tmp_path / "a" / "b"))
    assert out.is_dir() and list(out.iterdir()) == []  # the write probe is gone
