"""Shared fixtures: the bundled robots (loaded once), a fresh runner per test, and a bounded wait."""

from __future__ import annotations

import pytest
from polling import wait_for

import robots


@pytest.fixture(scope="session")
def ur5():
    return robots.load("ur5")


@pytest.fixture(scope="session")
def planar():
    return robots.load("planar_3r")


@pytest.fixture
def runner(ur5):
    """A runner on the UR5 with both ghosts, driven synchronously (its thread stopped at the end if started)."""
    from app.session.runner import Runner

    r = Runner(ur5)
    yield r
    r.stop()


def pytest_collection_modifyitems(config, items):
    # pytest-xdist's --dist loadgroup (pyproject's addopts): the Chromium tests run one after another on one
    # worker while the other tests share the rest; two software-rendered browsers at once starve each other.
    for item in items:
        if item.get_closest_marker("browser"):
            item.add_marker(pytest.mark.xdist_group("browser"))


__all__ = ["wait_for"]  # re-exported: the tests import it from here


@pytest.fixture(name="wait_for")
def wait_for_fixture():
    return wait_for


@pytest.fixture
def start_demo():
    """``start_demo(*argv)`` starts the demo as ``fi-demo --port 0 ARGV`` does and returns ``(url, demo)``;
    every demo it started is stopped at the end of the test."""
    from app import server

    started = []

    def start(*argv: str):
        srv, demo = server.start(server.build_parser().parse_args(["--port", "0", *argv]))
        started.append((srv, demo))
        return f"http://127.0.0.1:{srv.get_port()}", demo

    yield start
    for srv, demo in started:
        demo.stop()
        srv.stop()


@pytest.fixture
def make_demo():
    """``make_demo(model, ghosts=("dls", "pinv"), robots=None)``: an ``app.demo.Demo`` on its own local viser
    server (127.0.0.1, a free port) and a synchronously driven ``Runner``; ``robots`` is the dropdown's
    ``{name: (name, None)}`` (default: the model's own name). Every demo made is stopped at the end."""
    import viser

    from app.demo import Demo
    from app.session.runner import Runner

    made = []

    def make(model, ghosts=("dls", "pinv"), robots=None):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        choices = {name: (name, None) for name in (robots or [model.name])}
        made.append((server, Demo(server, Runner(model, ghosts=ghosts), choices)))
        return made[-1][1]

    yield make
    for server, demo in made:
        demo.stop()
        server.stop()


@pytest.fixture
def chromium():
    """Debian's headless Chromium, launched by Playwright with the repository's flags (a missing browser fails
    the test, it is never skipped)."""
    from browser_flags import CHROMIUM, CHROMIUM_ARGS

    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (apt-get install chromium) to run this test")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


@pytest.fixture
def classroom():
    """A classroom server (``fi-demo --classroom --students 3``) and its classroom; stopped after the test."""
    from app import server as app_server

    args = app_server.build_parser().parse_args(["--classroom", "--port", "0", "--scenario", "drag", "--students", "3"])
    server, room = app_server.start(args)
    yield server, room
    room.stop()
    server.stop()
