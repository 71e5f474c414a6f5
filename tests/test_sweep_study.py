"""N-dimensional grids and tiles: every cell of a 3-axis grid equals a single-robot run, the tile
plan covers every cell once with one value of each non-per-element gain per tile, and ``--axis`` parsing."""

from __future__ import annotations

import numpy as np
import pytest
from test_sweep_engine import _check_cells

import fi_core as fc
from app.sweep import engine, grid, scenario
from app.sweep.tiles import plan_tiles


@pytest.fixture(scope="module")
def case4():
    return scenario.from_robot(scenario="case4", duration=0.2)


def test_every_cell_of_a_three_axis_grid_equals_a_single_run(case4):
    p = case4.params
    g = grid.Grid(
        grid.parse_axis("gamma=1e2:1e4:2", p), grid.parse_axis("lambda_p=1,10", p), grid.parse_axis("alpha_f=0.5,2", p)
    )
    assert g.shape == (2, 2, 2) and g.size == 8
    result = engine.run_sweep(case4, g, tile_cells=3)
    assert result.metrics["max_position_error"].shape == (2, 2, 2) and result.final_q.shape == (2, 2, 2, 3)
    _check_cells(case4, g, result, [(0, 0, 0), (1, 1, 0), (0, 1, 1), (1, 0, 1)])  # (i_alpha, iy, ix)
    assert result.gains_at((1, 0, 1)) == {"gamma": 1e4, "lambda_p": 1.0, "alpha_f": 2.0}
    assert np.ptp(result.metrics["min_obstacle_distance"]) > 0  # alpha_f matters
    assert result.best is not None and len(result.best) == 3


def test_tiles_cover_every_cell_once_and_hold_one_value_of_each_scalar_gain(case4):
    p = case4.params
    g = grid.Grid(grid.parse_axis("alpha_f=1,2,3", p), grid.parse_axis("gamma=1:100:5", p))
    tiles = plan_tiles(g, 4)
    cells = np.concatenate(tiles)
    assert sorted(cells.tolist()) == list(range(g.size)) and all(len(t) <= 4 for t in tiles)
    assert not grid.is_per_element("alpha_f")
    for t in tiles:
        assert len(set(g.axis_indices(t)[0].tolist())) == 1  # one alpha_f per batch
    assert len(tiles) == 3 * 2  # 5 gammas per alpha value: 4 + 1


@pytest.mark.parametrize(
    ("text", "values"),
    [
        ("gamma=1e2:1e6:5:log", [1e2, 1e3, 1e4, 1e5, 1e6]),
        ("gamma=1e2:1e6:5", [1e2, 1e3, 1e4, 1e5, 1e6]),
        ("lambda_p=1:3:3:lin", [1.0, 2.0, 3.0]),
        ("lambda_p=0.5,2,7", [0.5, 2.0, 7.0]),
        ("lambda_p=4:4:1", [4.0]),
    ],
)
def test_axis_forms(case4, text, values):
    axis = grid.parse_axis(text, case4.params)
    np.testing.assert_allclose(axis.values, values, rtol=1e-12)
    assert axis.current == grid.get_gain(case4.params, axis.name) and axis.unit


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("gamma", "NAME=LOW:HIGH:N"),
        ("gamma=1:2", "NAME=LOW:HIGH:N"),
        ("gamma=2:1:3", "LOW < HIGH"),
        ("gamma=1:2:0", r"N in \[2, 64\]"),
        ("gamma=-1:2:3", "LOW > 0"),
        ("lambda_o=1:2:3", "needs the pose task"),
        ("power=1:2:3", "invalid gain='power'"),
        ("gamma=1:" + "9" * 400 + ":3", "NAME=LOW:HIGH:N"),
    ],
)
def test_bad_axes(case4, text, match):
    with pytest.raises(fc.InvalidParameterError, match=match):
        grid.parse_axis(text, case4.params)


def test_a_grid_has_two_to_six_different_axes_and_at_most_a_million_cells(case4):
    p = case4.params
    a = grid.parse_axis("gamma=1:2:2", p)
    with pytest.raises(fc.InvalidParameterError, match="2 to 6 GainAxis"):
        grid.Grid(a)
    with pytest.raises(fc.InvalidParameterError, match="different gains"):
        grid.Grid(a, grid.parse_axis("gamma=3:4:2", p))
    big = [grid.parse_axis(f"{n}=1:2:64", p) for n in ("gamma", "lambda_p", "alpha_f", "dls_delta")[:3]]
    big.append(grid.GainAxis("lambda_o", np.arange(1.0, 5.0), 1.0, "1/s"))
    with pytest.raises(fc.InvalidParameterError, match="at most 1000000 cells"):
        grid.Grid(*big)


def test_importing_the_app_and_the_sweep_imports_no_dask():
    import subprocess
    import sys

    code = (
        "import sys; import app, app.cli, app.server, app.sweep.cli, app.sweep.cluster, app.sweep.job, "
        "app.session.runner; print(sorted(m for m in ('dask', 'distributed') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
