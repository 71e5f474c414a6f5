"""The paper's qualitative claims, checked on fast versions of the four cases, and the reproduce CLI.

Each fast case uses a 4-10 ms step and is cut right after the events the claim is about, so a regression
in the core (the FI update, the modified law, the baselines, the obstacle row) fails a test here.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json

import numpy as np
import pytest

import fi_core as fc
from app import cli
from app.paper import cases, reproduce
from app.paper.reproduce import simulate


def fast(name: str, duration: float, dt: float = 0.004, **overrides) -> dict:
    """Every run of a case, shortened and coarsened, keyed by run label."""
    return {
        run.label: simulate(cases.build_run(name, run, duration=duration, dt=dt, **overrides), run)
        for run in cases.CASES[name].runs
    }


@pytest.fixture(scope="module")
def case1():
    return fast("case1", duration=3.5)  # through the first crossing of the shoulder axis (t ~ 2.7 s)


@pytest.fixture(scope="module")
def case2():
    return fast("case2", duration=6.8)  # out of reach over 2.5-5.5 s, then 1 s of recovery


@pytest.fixture(scope="module")
def case3():
    return fast("case3", duration=6.0, dt=0.005)  # pose unreachable over ~2.6-5.4 s


@pytest.fixture(scope="module")
def case4():
    return fast("case4", duration=5.0, dt=0.01)  # the first pass by the obstacle (~3-4 s)


def test_case1_fi_tracks_the_singular_neighbourhood_with_bounded_speeds(case1):
    fi, dls, pinv = case1["FI"].summary, case1["DLS"].summary, case1["pinv"].summary
    assert not any(s["diverged"] for s in (fi, dls, pinv))
    # Small error: the path misses the axis by 0.5 cm, the error stays within a few times that.
    assert fi["max_error"] < 1.5
    assert fi["rms_error"] < 0.5
    # Bounded joint speeds where the exact inverse needs the waist to swing by pi in a fraction of a second.
    assert fi["max_joint_speed"] < 3.0
    assert pinv["max_joint_speed"] > 15.0 * fi["max_joint_speed"]
    # pinv tracks (it is exact) but pays with speed; DLS gives up accuracy to be slower than pinv.
    assert pinv["max_error"] < 0.5 * fi["max_error"]
    assert dls["max_error"] > 3.0 * pinv["max_error"]
    assert dls["max_joint_speed"] < 0.5 * pinv["max_joint_speed"]
    # The waist: pinv swings it by ~pi, the FI does not.
    assert np.ptp(case1["pinv"].q[:, 0]) > 2.5
    assert np.ptp(case1["FI"].q[:, 0]) < 1.0


def test_case2_fi_is_bounded_outside_and_gamma_25_deviates_less_at_the_transition(case2):
    low, high = case2["FI, Γ = I"], case2["FI, Γ = 25 I"]
    for r in (low, high):
        s = r.summary
        assert len(s["reentry_times"]) == 1 and len(s["exit_times"]) == 1
        # Outside, the best possible error is the reference's distance beyond reach: the FI stays there.
        assert s["max_error_outside"] < 1.05 * s["max_reference_excess"] + 0.2
        assert s["max_joint_speed"] < 10.0
        # Recovery on re-entry: back to tracking within the following second.
        assert r.error_norm[-1] < 0.2 * s["transition_error"]
    assert high.summary["transition_error"] < 0.8 * low.summary["transition_error"]
    pinv = case2["pinv"].summary
    assert pinv["max_error_outside"] > 2.0 * pinv["max_reference_excess"]  # pinv does not stay bounded
    assert pinv["max_joint_speed"] > 20.0 * high.summary["max_joint_speed"]


def test_case3_the_larger_gain_wins(case3):
    pos = {k: r.summary["max_position_error"] for k, r in case3.items()}
    ori = {k: r.summary["max_orientation_error"] for k, r in case3.items()}
    p100, p10, o100 = "λp = 100, λo = 10", "λp = 10, λo = 10", "λp = 10, λo = 100"
    assert pos[p100] < pos[p10] < pos[o100]
    assert ori[o100] < ori[p10] < ori[p100]
    assert pos[o100] > 10.0 * pos[p100]
    assert ori[o100] < 0.95 * ori[p100]
    # The pose really is unreachable on the far side (otherwise there would be nothing to weigh).
    assert np.any(case3[p100].margin < -2.0)


def test_case4_closest_approach_grows_with_alpha(case4):
    runs = list(case4.values())
    alphas = [r.summary["alpha_f"] for r in runs]
    dist = [r.summary["min_obstacle_distance"] for r in runs]
    assert alphas == sorted(alphas) and alphas[0] == 0.0
    assert all(b > a for a, b in itertools.pairwise(dist)), dist
    assert dist[0] < 0.01  # alpha_f = 0: the end-effector goes right through mu, as the reference does
    assert dist[-1] > 0.2  # the largest gain keeps it beyond the sqrt(D_f) = 0.2 level curve


def test_case4_alpha_zero_is_plain_tracking(case4):
    """alpha_f = 0 zeroes the obstacle row: Theta's extra column stays 0 (P1), the motion is unchanged."""
    with_row = case4["α_f = 0"]
    setup = with_row.setup
    plain = dataclasses.replace(setup, params=setup.params.replace(obstacle=None), obstacle=None)
    without = simulate(plain)
    np.testing.assert_allclose(with_row.q, without.q, atol=1e-9)
    assert np.max(with_row.f) == 0.0


def test_runaway_runs_are_stopped_and_flagged_not_hidden(monkeypatch):
    monkeypatch.setattr(reproduce, "SPEED_CAP", 20.0)
    run = cases.CASES["case1"].runs[2]  # pinv: ~50 rad/s at the crossing
    result = simulate(cases.build_run("case1", run, duration=3.5, dt=0.004), run)
    s = result.summary
    assert s["diverged"] and 2.0 < s["stopped_at"] < 3.5
    assert "cap" in s["stop_reason"]
    assert s["max_joint_speed"] > 20.0  # the offending step is reported
    assert all(np.isfinite(v) for v in (s["max_error"], s["rms_error"], s["min_manipulability"]))


class _RunawayReference:
    """A reference whose speed overflows after t = 0.1 s, so that the core refuses the step."""

    def sample(self, t):
        v = np.array([1e308, 0.0, 0.0]) if t > 0.1 else np.zeros(3)
        return fc.ReferenceSample(np.array([0.0, 39.36, 62.94]), v, np.array([1.0, 0, 0, 0]), np.zeros(3))


def test_non_finite_steps_end_the_run_with_a_flag():
    setup = cases.build("case1", duration=0.5, dt=0.01)
    result = simulate(dataclasses.replace(setup, reference=_RunawayReference()))
    assert result.diverged and result.stopped_at == pytest.approx(0.11, abs=0.011)
    assert "non-finite" in result.summary["stop_reason"]
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.q_dot))


def test_cli_writes_csvs_figures_and_summary(tmp_path, capsys):
    assert reproduce.main(["case4", "--out", str(tmp_path), "--quick"]) == 0
    out = capsys.readouterr().out
    assert out.count("case4 α_f") == len(cases.CASES["case4"].runs)  # one progress line per run
    assert (tmp_path / "case4.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert len(summary) == len(cases.CASES["case4"].runs)
    required = {
        "case",
        "method",
        "params",
        "units",
        "max_error",
        "rms_error",
        "max_joint_speed",
        "min_manipulability",
        "alpha_f",
        "min_obstacle_distance",
    }
    for record in summary:
        assert required <= record.keys()
        assert record["case"] == "case4" and record["method"] == "fi" and record["units"] == "m"
        assert record["params"]["gamma"] == 5.0
        csv_path = tmp_path / f"case4_{cases.RunSpec('', 'fi', (('alpha_f', record['alpha_f']),)).key}.csv"
        with csv_path.open() as fh:
            rows = list(csv.reader(fh))
        header, body = rows[0], np.array(rows[1:], dtype=float)
        assert header[0] == "t_s" and "e_norm_m" in header and "f" in header and "qdot_norm_rad_s" in header
        assert 10 < len(body) <= reproduce.CSV_ROWS + 1 and np.all(np.isfinite(body))


def test_summary_fields_of_the_zebra_cases():
    c2 = simulate(cases.build_run("case2", cases.CASES["case2"].runs[2], duration=6.8, dt=0.008))
    s = c2.summary
    assert s["units"] == "cm" and s["method"] == "dls"
    assert s["params"] == {"lambda": 2.0, "dls_delta": 300.0, "dls_w0": 1000.0}
    assert s["transition_error"] == max(s["transition_errors"])
    c3 = simulate(cases.build("case3", duration=1.5, dt=0.01, lambda_p=10.0, lambda_o=100.0))
    s = c3.summary
    assert s["params"] == {"gamma": 25.0, "lambda_p": 10.0, "lambda_o": 100.0}
    assert (s["lambda_p"], s["lambda_o"]) == (10.0, 100.0)
    assert s["max_position_error"] == s["max_error"] and s["max_orientation_error"] >= 0.0


def test_unknown_case_is_a_clear_error_with_a_nonzero_exit(tmp_path, capsys):
    assert reproduce.main(["case9", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown case 'case9'" in err and "case1, case2, case3, case4, all" in err
    assert not (tmp_path / "summary.json").exists()
    assert cli.main(["reproduce", "bogus", "--out", str(tmp_path)]) != 0
    assert reproduce.main(["case1", "--units", "mm", "--out", str(tmp_path)]) == 2
    assert "invalid choice: 'mm'" in capsys.readouterr().err


@pytest.mark.parametrize(("name", "power"), [("case1", 3), ("case3", 3), ("case4", 2)])
def test_w_and_w0_carry_one_length_per_position_row(name, power, tmp_path):
    """w of the task rows (the w DLS compares with w0) scales with length^power: Case III's pose task is
    cm^3 (its orientation rows are unitless), the planar arm m^2; summary and CSV say so."""
    short = {"duration": 0.01, "dt": 0.01}
    cm, m = simulate(cases.build(name, "cm", **short)), simulate(cases.build(name, "m", **short))
    assert cm.manipulability[0] / m.manipulability[0] == pytest.approx(100.0**power, rel=1e-9)
    units = cm.summary["param_units"]
    assert units["dls_w0"] == units["manipulability"] == f"cm^{power}"
    reproduce.write_csv(cm, tmp_path / "run.csv")
    assert f"w_cm{power}" in (tmp_path / "run.csv").read_text().splitlines()[0].split(",")
