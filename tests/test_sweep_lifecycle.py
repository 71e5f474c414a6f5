"""The browser's gain-map worker, from outside: it dies within seconds of a
``kill -9`` of the real ``fi-demo`` server (with and without a Dask cluster), a sweep is cancelled when every
browser has left, and cell counts a browser sends as 2.5 or 1.0000001 are refused, not truncated."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import psutil
import pytest
from conftest import wait_for

from app.guard.viser_hooks import gui_uuid
from tests.ws_client import WsClient

REPO = Path(__file__).resolve().parent.parent
DEADLINE = 120.0


def _update(uuid: str, value) -> dict:
    return {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}}


def _widgets(client: WsClient) -> dict[str, str]:
    """Label -> uuid of every GUI widget the server has sent."""
    found = {}
    for m in client.messages:
        props = m.get("props") if isinstance(m.get("props"), dict) else {}
        if m.get("type", "").startswith("Gui") and "label" in props and "uuid" in m:
            found.setdefault(props["label"], m["uuid"])
    return found


def _alive(processes) -> list[psutil.Process]:
    out = []
    for p in processes:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


@pytest.mark.parametrize("cluster", [[], ["--workers", "1"]], ids=["in-worker", "dask"])
def test_kill_9_of_the_server_ends_the_gain_map_worker_and_its_children(cluster):
    cmd = [sys.executable, "-m", "app.cli", "--port", "0", "--ghosts", "none", "--scenario", "circle", *cluster]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    server = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env, cwd=REPO)
    try:
        port = None
        for line in server.stdout:  # "fi-demo: ur5 running, open http://127.0.0.1:PORT"
            match = re.search(r"running, open http://127\.0\.0\.1:(\d+)", line)
            if match:
                port = int(match.group(1))
                break
        assert port, "the server did not start"
        client = WsClient(port, f"http://127.0.0.1:{port}").handshake()
        assert wait_for(lambda: client.pump(0.1) or "Sweep" in _widgets(client), timeout=DEADLINE)
        widgets = _widgets(client)
        client.send(_update(widgets["Duration [s]"], 20.0))  # minutes of work: it must not finish by itself
        client.send(_update(widgets["Sweep"], True))
        parent = psutil.Process(server.pid)
        seen: set[psutil.Process] = set()
        dask = bool(cluster)

        def working() -> bool:
            client.pump(0.05)
            seen.update(parent.children(recursive=True))
            workers = [p for p in seen if "spawn_main" in " ".join(_cmdline(p))]
            return len(workers) >= (2 if dask else 1)  # the gain-map worker (and its Dask worker)

        assert wait_for(working, timeout=DEADLINE, every=0.2), [(_cmdline(p)[:3]) for p in seen]
        seen.update(parent.children(recursive=True))
        os.kill(server.pid, signal.SIGKILL)
        server.wait(DEADLINE)
        assert wait_for(lambda: not _alive(seen), timeout=DEADLINE, every=0.2), [_cmdline(p) for p in _alive(seen)]
    finally:
        if server.poll() is None:
            server.kill()
            server.wait(DEADLINE)


def _cmdline(p: psutil.Process) -> list[str]:
    try:
        return p.cmdline()
    except psutil.Error:
        return []


def test_a_sweep_is_cancelled_when_every_browser_has_left(start_demo):
    url, demo = start_demo("--ghosts", "none", "--scenario", "drag")
    port = int(url.rsplit(":", 1)[1])
    client = WsClient(port, url).handshake()
    panel = demo.gui.teach.sweep
    client.send(_update(gui_uuid(panel.gui_duration), 20.0))
    client.send(_update(gui_uuid(panel.gui_sweep), True))
    sweeps = demo.runner.session.teaching.sweeps
    assert wait_for(lambda: demo.runner.frame.sweep.state == "running", timeout=DEADLINE)
    job = sweeps.job
    client.close()
    assert wait_for(lambda: demo.runner.frame.sweep.state == "cancelled", timeout=DEADLINE), demo.runner.frame.sweep
    assert wait_for(lambda: not job.worker_alive, timeout=DEADLINE)


@pytest.mark.parametrize("count", [2.5, 1.0000001])
def test_a_fractional_cell_count_from_a_browser_is_refused(start_demo, count):
    url, demo = start_demo("--ghosts", "none", "--scenario", "drag")
    port = int(url.rsplit(":", 1)[1])
    client = WsClient(port, url).handshake()
    panel = demo.gui.teach.sweep
    client.send(_update(gui_uuid(panel.gui_nx), count))
    client.send(_update(gui_uuid(panel.gui_sweep), True))

    def refused() -> bool:
        notice = demo.runner.frame.notice or ""
        return "rejected" in notice and "sweep grid x" in notice

    assert wait_for(refused, timeout=DEADLINE), demo.runner.frame.notice
    assert f"{count}" in demo.runner.frame.notice
    assert demo.runner.frame.sweep.state == "idle" and demo.runner.session.teaching.sweeps.job is None
    client.close()
