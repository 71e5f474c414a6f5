"""The render rate gives way to many browsers and to a simulation behind real time (app.demo.render_hz)."""

from __future__ import annotations

import pytest

from app import demo


@pytest.mark.parametrize(
    ("clients", "behind", "hz"),
    [
        (0, False, demo.RENDER_HZ),
        (1, False, demo.RENDER_HZ),
        (25, False, demo.RENDER_HZ),
        (50, False, 30.0),
        (64, False, demo.CLIENT_FRAMES_PER_S / 64),
        (1, True, demo.SLOW_RENDER_HZ),
        (25, True, demo.SLOW_RENDER_HZ),
        (40, True, demo.BEHIND_CLIENT_FRAMES_PER_S / 40),
        (50, True, demo.MIN_RENDER_HZ),
        (10_000, False, demo.MIN_RENDER_HZ),
        (10_000, True, demo.MIN_RENDER_HZ),
    ],
)
def test_render_rate(clients, behind, hz):
    assert demo.render_hz(clients, behind) == pytest.approx(hz)


@pytest.mark.parametrize("behind", [False, True])
def test_frames_sent_over_all_clients_stay_within_the_budget(behind):
    budget = demo.BEHIND_CLIENT_FRAMES_PER_S if behind else demo.CLIENT_FRAMES_PER_S
    rates = [demo.render_hz(n, behind) for n in range(1, 151)]
    assert all(a >= b for a, b in zip(rates, rates[1:], strict=False))  # more browsers: never faster
    assert all(n * hz <= budget + 1e-9 for n, hz in enumerate(rates, 1) if hz > demo.MIN_RENDER_HZ)
    assert all(
        slow <= fast for slow, fast in zip(rates, (demo.render_hz(n, False) for n in range(1, 151)), strict=True)
    )
