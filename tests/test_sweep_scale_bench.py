"""The Dask scaling benchmark (benchmarks/sweep_scale.py) runs end to end with --quick and prints its table:
every configuration computed the same numbers; no timing is checked (timings are the benchmark's output)."""

from __future__ import annotations

from benchmarks import sweep_scale as bench


def test_quick_run_prints_the_table_and_the_same_numbers_everywhere(capsys):
    assert bench.main(["--quick", "--tiles", "16,64"]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = bench.HEADER.splitlines()
    table = lines[lines.index(header[0]) :]
    assert table[:2] == header
    rows = [[cell.strip() for cell in line.strip("|").split("|")] for line in table[2:]]
    assert [(r[0], r[1]) for r in rows] == [(w, t) for t in ("16", "64") for w in ("here", "1 worker", "2 workers")]
    assert all(r[-1] == "yes" for r in rows)  # identical numbers in this process and on 1 or 2 workers
    assert all(float(r[3]) > 0 and float(r[4]) > 0 for r in rows) and [r[2] for r in rows] == ["4"] * 3 + ["1"] * 3
