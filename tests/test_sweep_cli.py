"""``fi-demo sweep``: the files it writes, and one line + exit 2 for every bad argument."""

from __future__ import annotations

import csv
import json
import os

import numpy as np
import pytest

from app import cli as app_cli
from app.sweep import cli
from app.sweep.progress import ProgressBar


def test_sweep_writes_csv_png_and_summary(tmp_path, capsys):
    out = tmp_path / "a" / "b"
    code = app_cli.main(["sweep", "--grid", "3x2", "--duration", "0.2", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "\r" not in captured.err and "%" not in captured.err  # no progress bar when stderr is not a terminal
    assert "1 tiles run, 0 resumed" in captured.out
    hint = captured.out.split("on the grid's edge (")[1]  # 2 values of Λ_p: every cell is on its edge
    assert "Λ_p = " in hint and hint.rstrip().endswith("extend the range")
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "sweep.csv", "sweep.png", "tiles"]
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
        (["--grid", "9" * 5000 + "x2"], "invalid --grid '99999"),  # int() of 5000 digits raised ValueError
        (["--grid", "12x12", "--axis", "gamma=1:2:2", "--axis", "lambda_p=1:2:2"], "--axis replaces"),
        (["--axis", "gamma=1:2:2"], "--axis given 1 times"),
        (["--axis", "gamma=1:2:2", "--axis", "gamma=3:4:2"], "different gains on every axis"),
        (["--axis", "gamma=0:2:3", "--axis", "lambda_p=1:2:2"], "LOW > 0"),
        (["--axis", "gamma=1,3,2", "--axis", "lambda_p=1:2:2"], "strictly increasing"),
        (["--axis", "lambda_p=1:2000:3", "--axis", "gamma=1:2:2"], "lambda_p values in (0, 1000]"),
        (["--axis", "gamma=1:2:65", "--axis", "lambda_p=1:2:2"], "N in [2, 64]"),
        (["--axis", "gamma", "--axis", "lambda_p=1:2:2"], "NAME=LOW:HIGH:N"),
        (["--tile-cells", "2.5"], "invalid --tile-cells '2.5'"),
        (["--tile-cells", "0"], "invalid --tile-cells '0'"),
        (["--workers", "2", "--scheduler", "tcp://h:1"], "give one"),
        (["--workers", "1.0000001"], "invalid --workers '1.0000001'"),
        (["--robot", "planar_3r", "--robot", "ur5", "--scenario", "circle"], "differ in units"),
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


def test_outputs_that_cannot_be_written_are_refused_before_any_work(tmp_path, capsys):
    taken = tmp_path / "taken"
    (taken / "sweep.csv").mkdir(parents=True)  # was found only after the whole sweep had run
    tiles_file = tmp_path / "tiles_file"
    tiles_file.mkdir()
    (tiles_file / "tiles").write_text("not a directory")
    cases = [
        (str(tmp_path / ("n" * 300)), "a name of 300 bytes"),  # ENAMETOOLONG after the sweep, before
        (str(taken), "sweep.csv is a directory"),
        (str(tiles_file), "tiles is not a writable directory"),
    ]
    for out, match in cases:
        code = cli.main(["--grid", "2x2", "--duration", "0.1", "--out", out])
        err = capsys.readouterr().err
        assert code == 2, out
        assert err.count("\n") == 1 and match in err and "Traceback" not in err, err
    assert sorted(p.name for p in taken.iterdir()) == ["sweep.csv"]  # nothing written beside it
    assert sorted(os.listdir(tmp_path)) == ["taken", "tiles_file"]


def test_resume_skips_the_tiles_already_written(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["--grid", "3x2", "--duration", "0.1", "--scenario", "circle", "--tile-cells", "2", "--out", str(out)]
    assert cli.main(args) == 0
    first = (out / "sweep.csv").read_bytes()
    tiles = sorted((out / "tiles").glob("*.npz"))
    assert len(tiles) == 3
    tiles[1].unlink()  # as if interrupted before this tile finished
    (out / "sweep.csv").unlink()
    capsys.readouterr()
    assert cli.main([*args, "--resume"]) == 0
    assert "1 tiles run, 2 resumed" in capsys.readouterr().out
    assert (out / "sweep.csv").read_bytes() == first
    assert cli.main(args) == 0  # without --resume: every tile again
    assert "3 tiles run, 0 resumed" in capsys.readouterr().out
    code = cli.main([*args[:-4], "--tile-cells", "3", "--out", str(out), "--resume"])  # another study
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--tile-cells 2" in err, err


def test_several_scenarios_and_three_axes_in_one_study(tmp_path):
    out = tmp_path / "study"
    args = ["--robot", "ur5", "--robot", "panda", "--scenario", "circle", "--duration", "0.1"]
    args += ["--axis", "gamma=1e3:1e5:2", "--axis", "lambda_p=1,10", "--axis", "lambda_o=2:8:2:lin"]
    assert cli.main([*args, "--quiet", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert len(rows) == 2 * 8
    assert [r["scenario"] for r in rows[::8]] == ["ur5, circle, pose", "panda, circle, pose"]
    assert {"ix", "iy", "i2", "gamma_per_s_m2", "lambda_p_per_s", "lambda_o_per_s"} <= set(rows[0])
    assert [(r["ix"], r["iy"], r["i2"]) for r in rows[:3]] == [("0", "0", "0"), ("1", "0", "0"), ("0", "1", "0")]
    assert sorted({r["lambda_o_per_s"] for r in rows}) == ["2", "8"]
    summary = json.loads((out / "summary.json").read_text())
    scores = [float(r["score_m"]) for r in rows]
    best = summary["best"]
    assert best["score"] == pytest.approx(min(scores))
    row = rows[8 * best["family"] + 4 * best["i2"] + 2 * best["iy"] + best["ix"]]
    assert float(row["score_m"]) == pytest.approx(best["score"]) and row["scenario"] == best["scenario"]
    assert [f["grid"]["shape"] for f in summary["families"]] == [[2, 2, 2], [2, 2, 2]]
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_progress_bar_shows_cells_rate_and_eta():
    import io

    now = [100.0]
    stream = io.StringIO()
    bar = ProgressBar(1000, stream=stream, enabled=True, clock=lambda: now[0])
    bar(0.0, "0/1000 cells")
    now[0] += 10.0
    bar(0.25, "250/1000 cells")
    assert "250/1000 cells" in bar.line and "25 cells/s" in bar.line and "ETA 0:30" in bar.line
    assert stream.getvalue().count("\r") == 2
    now[0] += 30.0
    bar(1.0, "1000/1000 cells")
    assert "in 0:40" in bar.line
    bar.close()
    assert stream.getvalue().endswith("\n")
    quiet = io.StringIO()  # not a terminal: nothing drawn
    silent = ProgressBar(10, stream=quiet)
    silent(0.5, "5/10 cells")
    assert quiet.getvalue() == "" and "5/10 cells" in silent.line


def test_missing_out_is_a_usage_error(capsys):
    assert cli.main(["--grid", "2x2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err


def test_grid_and_duration_parsers():
    assert cli.parse_grid("12x12") == (12, 12)
    assert cli.parse_grid("64X3") == (64, 3)
    assert cli.parse_duration("20") == 20.0
