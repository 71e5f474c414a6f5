"""``fi-demo sweep``: the files it writes, and one line + exit 2 for every bad argument."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from app import cli as app_cli
from app.sweep import cli


def test_sweep_writes_csv_png_and_summary(tmp_path, capsys):
    out = tmp_path / "a" / "b"
    code = app_cli.main(["sweep", "--grid", "3x2", "--duration", "0.2", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "%" in captured.out and "cells" in captured.out  # progress was printed
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "sweep.csv", "sweep.png"]
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert len(rows) == 6
    assert {"gamma_per_s_m2", "lambda_p_per_s", "max_position_error_m", "rms_position_error_m"} <= set(rows[0])
    assert {"max_joint_speed_rad_s", "min_manipulability_m3", "diverged"} <= set(rows[0])
    assert "min_obstacle_distance_m" not in rows[0]  # no obstacle in this scenario
    summary = json.loads((out / "summary.json").read_text())
    assert summary["grid"]["shape_ny_nx"] == [2, 3]
    assert summary["grid"]["x"]["unit"] == "1/(s·m²)" and summary["units"]["max_position_error"] == "m"
    best = summary["best"]
    scores = [float(r["score_m"]) for r in rows]
    assert best["score"] == pytest.approx(min(scores))
    row = rows[best["iy"] * 3 + best["ix"]]
    assert float(row["gamma_per_s_m2"]) == pytest.approx(best["gains"]["gamma"], rel=1e-5)
    assert "max_position_error" in summary["score"]
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_obstacle_case_reports_the_closest_approach(tmp_path):
    out = tmp_path / "o"
    args = ["--scenario", "case4", "--x", "alpha_f", "--y", "gamma", "--grid", "2x2", "--duration", "0.2"]
    assert cli.main([*args, "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    distance = np.array([float(r["min_obstacle_distance_m"]) for r in rows])
    assert np.all(np.isfinite(distance)) and np.all(distance > 0)
    assert "alpha_f" in rows[0] and "gamma_per_s_m2" in rows[0]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--x", "speed"], "invalid gain='speed'"),
        (["--x", "gamma", "--y", "gamma"], "two different gains"),
        (["--x", "dls_w0"], "needs method 'dls'"),
        (["--grid", "0x12"], "invalid --grid '0x12'"),
        (["--grid=-3x4"], "invalid --grid '-3x4'"),
        (["--grid", "65x65"], "invalid --grid '65x65'"),
        (["--grid", "12"], "invalid --grid '12'"),
        (["--grid", "axb"], "invalid --grid 'axb'"),
        (["--duration", "0"], "invalid --duration '0'"),
        (["--duration=-1"], "invalid --duration '-1'"),
        (["--duration", "20.5"], "invalid --duration '20.5'"),
        (["--duration", "nan"], "invalid --duration 'nan'"),
        (["--duration", "soon"], "invalid --duration 'soon'"),
        (["--robot", "r2d2"], "r2d2"),
        (["--scenario", "spiral"], "invalid scenario='spiral'"),
        (["--task", "twist"], "invalid task='twist'"),
        (["--robot", "planar_3r", "--task", "pose"], "planar arm"),
        (["--bogus"], "unrecognized arguments"),
    ],
)
def test_bad_arguments_get_one_line_and_exit_2(tmp_path, capsys, args, match):
    out = tmp_path / "never"
    code = cli.main([*args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("fi-demo sweep: error: ") and "Traceback" not in err
    assert match in err
    assert not out.exists()


def test_bad_out_gets_one_line_and_exit_2(tmp_path, capsys):
    a_file = tmp_path / "file.txt"
    a_file.write_text("keep me")
    cases = [
        ("", "invalid --out ''"),
        (str(a_file), "is a file"),
        (str(a_file / "sub"), "lies under the file"),
        ("/proc/fi-demo-sweep-test", "is not writable"),  # even root cannot create entries in /proc
    ]
    for out, match in cases:
        code = cli.main(["--grid", "2x2", "--duration", "0.1", "--out", out])
        err = capsys.readouterr().err
        assert code == 2, out
        assert err.count("\n") == 1 and match in err, err
    assert a_file.read_text() == "keep me"


def test_missing_out_is_a_usage_error(capsys):
    assert cli.main(["--grid", "2x2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err


def test_grid_and_duration_parsers():
    assert cli.parse_grid("12x12") == (12, 12)
    assert cli.parse_grid("64X3") == (64, 3)
    assert cli.parse_duration("20") == 20.0
