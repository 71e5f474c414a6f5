"""Shared fixtures: the bundled robots (loaded once), a fresh runner per test, and a bounded wait."""

from __future__ import annotations

import time

import pytest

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


def wait_for(predicate, timeout=20.0, every=0.02):
    """Poll ``predicate`` until true or ``timeout`` s; returns its last value (never a fixed sleep)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(every)
    return predicate()


@pytest.fixture(name="wait_for")
def wait_for_fixture():
    return wait_for
