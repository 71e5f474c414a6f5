"""Pacing against an injected clock: real time, catch-up, the debt cap and the real-time factor, exactly.

No sleeping: a fake clock is advanced by hand (or by each reading, to play a slow machine) and the
runner's loop body (``Runner.tick``) is called directly.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

import fi_core as fc
from app.session import commands as cmd
from app.session.pacing import Pacer, RateMeter
from app.session.runner import Runner


class FakeClock:
    """A clock that moves only when told to, plus ``per_read`` seconds at every reading (a slow machine)."""

    def __init__(self, per_read: float = 0.0) -> None:
        self.now = 100.0
        self.per_read = per_read

    def __call__(self) -> float:
        self.now += self.per_read
        return self.now


@pytest.fixture
def clock():
    return FakeClock()


@pytest.fixture
def paced(ur5, clock):
    r = Runner(ur5, ghosts=(), clock=clock)
    r.submit(cmd.SetTargetSource("circle"))  # a moving target: a still one rests after a second (test_rest.py)
    r.process_pending()
    return r


def test_the_steps_due_follow_the_clock(paced, clock):
    clock.now += 0.004
    assert paced.tick() == 4
    clock.now += 0.010
    assert paced.tick() == 10
    assert paced.frame.t == pytest.approx(0.014)


def test_a_late_wake_up_is_caught_up_and_the_debt_is_capped(paced, clock):
    clock.now += 0.050
    assert paced.tick() == 50  # caught up in one go
    clock.now += 5.0  # a 5 s stall: at most max_lag (0.1 s) is owed
    assert paced.tick() == 100
    clock.now += 0.0005
    assert paced.tick() == 0  # half a step: owed, not run


def test_time_scale_and_pause(paced, clock):
    paced.submit(cmd.SetTimeScale(0.5))
    paced.process_pending()
    clock.now += 0.020
    assert paced.tick() == 10
    paced.submit(cmd.SetPlaying(False))
    clock.now += 1.0
    assert paced.tick() == 0
    paced.submit(cmd.SetPlaying(True))
    paced.process_pending()
    clock.now += 0.004
    assert paced.tick() == 2  # the pause owes nothing


def test_real_time_factor_over_a_window(paced, clock):
    for _ in range(300):
        clock.now += 0.004
        paced.tick()
    assert paced.frame.rtf == pytest.approx(1.0, abs=1e-9)
    assert paced.frame.step_rate == pytest.approx(1000.0, rel=1e-9)


def test_a_slow_machine_runs_slower_than_real_time_instead_of_spiralling(ur5):
    slow = FakeClock(per_read=0.004)  # every step costs 4 ms of the clock: four times slower than real time
    r = Runner(ur5, ghosts=(), clock=slow)
    ran = [r.tick() for _ in range(400)]
    assert max(ran) <= 3  # a batch stops after two batch periods: frames keep coming
    assert r._pacer.owed <= 0.1 + 1e-12  # the debt stays capped
    assert 0.1 < r.frame.rtf < 0.5


def test_pacer_and_rate_meter_validate_and_reset():
    with pytest.raises(fc.InvalidParameterError, match="max_lag"):
        Pacer(1e-3, 1e-4, 0.0)
    meter = RateMeter(0.0)
    meter.update(2.0, 1.0, 1000, True)
    assert meter.rtf == pytest.approx(0.5) and meter.step_rate == pytest.approx(500.0)
    meter.update(2.5, 0.0, 1000, True)  # the session clock restarted (Reset): a new window
    meter.update(3.5, 1.0, 2000, True)
    assert meter.rtf == pytest.approx(1.0)
    meter.update(4.0, 1.0, 2000, False)
    assert meter.rtf == 0.0


def test_the_session_layer_imports_no_viser():
    code = (
        "import importlib, pkgutil, sys, app.session\n"
        "for m in pkgutil.iter_modules(app.session.__path__):\n"
        "    importlib.import_module('app.session.' + m.name)\n"
        "import app.view.handlers\n"
        "assert 'viser' not in sys.modules, sorted(k for k in sys.modules if 'viser' in k)\n"
        "print(len([m for m in sys.modules if m.startswith('app.session.')]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) >= 14
