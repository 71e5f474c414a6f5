"""A sweep scenario that logs every batched simulation it builds and can raise on chosen cells, for the tests
of tiles, retries and resume. Importable by Dask workers (they inherit the test process's ``sys.path``).

Each ``simulation()`` call (one per tile, plus reruns after a divergence) appends one line to ``log``:
``"<hit> <B>"``, ``hit`` 1 when the batch holds a cell with ``lambda_p == fail_lambda``. The first
``fail_times`` calls that hit raise ``RuntimeError("injected fault")``; the file is the count across
processes (appends of one short line are atomic).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.sweep.scenario import Scenario


@dataclass(frozen=True, eq=False)
class LoggingScenario(Scenario):
    log: str = ""
    """File that gets one line per batched simulation built."""
    fail_lambda: float = -1.0
    """A batch holding a cell with this Λ_p raises (while ``fail_times`` lasts)."""
    fail_times: int = 0
    """How many such batches raise (2 or more: the tile fails even after its retry)."""

    def simulation(self, params=None, batch=None):
        lam = np.atleast_1d((params or self.params).lambda_p)
        hit = bool(np.any(np.isclose(lam, self.fail_lambda, rtol=1e-12)))
        earlier = sum(1 for line in read_log(self.log) if line[0]) if hit else 0
        with open(self.log, "a") as fh:
            fh.write(f"{int(hit)} {lam.size}\n")
        if hit and earlier < self.fail_times:
            raise RuntimeError("injected fault")
        return super().simulation(params, batch)


def logging(scenario: Scenario, log: Path, fail_lambda: float = -1.0, fail_times: int = 0) -> LoggingScenario:
    fields = {f.name: getattr(scenario, f.name) for f in dataclasses.fields(Scenario)}
    return LoggingScenario(**fields, log=str(log), fail_lambda=fail_lambda, fail_times=fail_times)


def read_log(log) -> list[tuple[int, int]]:
    """``[(hit, B), ...]``: one entry per batched simulation built so far."""
    path = Path(log)
    if not path.exists():
        return []
    return [tuple(int(v) for v in line.split()) for line in path.read_text().splitlines() if line.strip()]
