"""``fi-demo atlas``: the files it writes, the zero set it reports, and one line + exit 2
for every bad argument (through the real command line)."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from app import cli as app_cli


def test_atlas_writes_png_csv_and_summary(tmp_path, capsys):
    out = tmp_path / "a" / "b"
    code = app_cli.main(["atlas", "--robot", "ur5", "--joints", "2,3", "--grid", "16x9", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "joints 2 (shoulder_lift_joint) x 3 (elbow_joint)" in captured.out
    assert sorted(p.name for p in out.iterdir()) == ["atlas.csv", "atlas.json", "atlas.png"]
    rows = list(csv.DictReader((out / "atlas.csv").open()))
    assert len(rows) == 16 * 9
    assert list(rows[0]) == ["shoulder_lift_joint_rad", "elbow_joint_rad", "sigma_min", "w"]
    q2 = sorted({float(r["shoulder_lift_joint_rad"]) for r in rows})
    assert len(q2) == 16 and q2[0] == pytest.approx(-math.pi) and q2[-1] == pytest.approx(math.pi)
    summary = json.loads((out / "atlas.json").read_text())
    assert summary["robot"] == "ur5" and summary["task"] == "pose"
    assert summary["x"]["joint"] == 2 and summary["y"]["name"] == "elbow_joint" and summary["y"]["cells"] == 9
    # 9 cells over ±π put one row exactly at q3 = 0, the elbow singularity: σ_min is 0 there.
    zero = [float(r["sigma_min"]) for r in rows if abs(float(r["elbow_joint_rad"])) < 1e-9]
    assert len(zero) == 16 and max(zero) < 1e-12
    assert summary["singular_cells"] >= 16
    assert abs(math.sin(summary["most_singular_cell"]["q_y_rad"])) < 1e-9  # q3 = 0 or ±π
    assert (out / "atlas.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*partial"))


def test_the_planar_arm_maps_its_plane_by_default(tmp_path):
    out = tmp_path / "p"
    argv = ["atlas", "--robot", "planar_3r", "--joints", "1,3", "--preset", "stretched singular", "--grid", "8x7"]
    assert app_cli.main([*argv, "--out", str(out)]) == 0
    summary = json.loads((out / "atlas.json").read_text())
    assert summary["task"] == "position"
    rows = list(csv.DictReader((out / "atlas.csv").open()))
    # q2 = 0: singular wherever q3 = 0 or ±π, whatever q1 (7 cells over ±π: q3 = -π, 0, π).
    sigma = {float(r["joint3_rad"]): float(r["sigma_min"]) for r in rows}
    for q3 in (-math.pi, 0.0, math.pi):
        assert sigma[min(sigma, key=lambda v: abs(v - q3))] < 1e-9
    assert np.median(list(sigma.values())) > 0.1


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--joints", "2,2"], "invalid --joints '2,2': expected two different joints among 1 (shoulder_pan_joint)"),
        (["--joints", "0,3"], "invalid --joints '0,3'"),
        (["--joints", "2"], "invalid --joints '2'"),
        (["--grid", "1x5"], "invalid --grid '1x5': expected NXxNY with 2 <= NX, NY <= 512"),
        (["--grid", "abc"], "invalid --grid 'abc'"),
        (["--robot", "r2d2"], "invalid --robot 'r2d2'"),
        (["--task", "orientation"], "invalid --task 'orientation': expected one of position, pose"),
        (["--preset", "upside down"], "invalid --preset 'upside down': expected one of 'default'"),
        (["--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(tmp_path, capsys, argv, message):
    out = tmp_path / "never"
    code = app_cli.main(["atlas", *argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("fi-demo atlas: error: ") and err.count("\n") == 1, err
    assert message in err
    assert not out.exists()


def test_an_out_that_is_a_file_is_refused_by_the_real_cli(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    run = subprocess.run(
        [sys.executable, "-m", "app.cli", "atlas", "--grid", "4x4", "--out", str(blocker)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.strip().startswith("fi-demo atlas: error: invalid --out") and "Traceback" not in run.stderr
    missing = subprocess.run(
        [sys.executable, "-m", "app.cli", "atlas", "--grid", "4x4"], capture_output=True, text=True, timeout=120
    )
    assert missing.returncode == 2 and "--out" in missing.stderr and missing.stderr.count("\n") == 1
