"""The recorded run as one plain CSV file: one header row whose column names carry the units, then the rows.

Long format: one row per arm and instant (``arm`` is "main", "fi", "dls" or "pinv"; ``method`` its label).
No comment line, so any CSV reader (Python's ``csv``, pandas, a spreadsheet) reads the header as is.

* ``t_s`` is the time from the first exported row (the file starts at 0), ``session_t_s`` the session clock
  the status line and the plots show (0 at Reset, a robot switch or a case load; never running backwards);
* ``q<i>_rad`` are the joint angles as simulated (continuous: a joint that turned twice reads 12.6 rad), and
  ``q<i>_wrapped_rad`` the same angle wrapped into [-pi, pi);
* every other column is SI, its unit in its name (``_m``, ``_rad_per_s``, ``_m3`` ...; ``sigma_min``, the
  smallest singular value of the task Jacobian, mixes m and 1 in the pose task, so it has none); wxyz;
  ``speed_commanded`` is ||u|| before the joint speed limit, ``speed_applied`` after it; ``residual`` is
  ||K Theta - I||_F (FI only, else 0); ``f`` the obstacle function of eq. (36) (0 without the obstacle).
"""

from __future__ import annotations

import io

import numpy as np

from app.session.history import HistoryView

UNITS = {
    "target_x": "m", "target_y": "m", "target_z": "m",
    "ee_x": "m", "ee_y": "m", "ee_z": "m",
    "error_position": "m",
    "speed_commanded": "rad_per_s", "speed_applied": "rad_per_s",
}  # fmt: skip
"""Unit suffix of the history columns that have one (q and qdot are handled by name)."""


def column_name(column: str, w_unit: str) -> str:
    """The CSV name of a history column, its unit appended (``q3`` -> ``q3_rad``)."""
    if column.startswith("qdot"):
        return f"{column}_rad_per_s"
    if column.startswith("q") and column[1:].isdigit():
        return f"{column}_rad"
    if column == "manipulability":
        return f"{column}_{ {'m³': 'm3', 'm²': 'm2'}.get(w_unit, w_unit) }"
    unit = UNITS.get(column)
    return f"{column}_{unit}" if unit else column


def header(columns: tuple[str, ...], n_dof: int, w_unit: str) -> list[str]:
    """The header row: arm, method, t_s, session_t_s, then each column (the wrapped angles after q)."""
    names = ["arm", "method", "t_s", "session_t_s"]
    for column in columns[1:]:
        names.append(column_name(column, w_unit))
        if column == f"q{n_dof}":
            names += [f"q{i + 1}_wrapped_rad" for i in range(n_dof)]
    return names


def wrap(angles: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi), rad."""
    return (angles + np.pi) % (2 * np.pi) - np.pi


def run_csv(history: HistoryView, n_dof: int, labels: dict[str, str], w_unit: str = "m³") -> bytes:
    """The run as CSV bytes (see the module docstring).

    Args:
        history: The recorded rows (a frame's view: never a row recorded after it).
        n_dof: Joints of the robot (the q columns).
        labels: Text per arm name for the ``method`` column (arms without one use their name).
        w_unit: Unit of the manipulability of the task ("m³" or "m²").
    """
    tables = {name: buf.last() for name, buf in history.buffers.items()}
    tables = {name: rows for name, rows in tables.items() if len(rows)}
    start = min((rows[0, 0] for rows in tables.values()), default=0.0)
    out = io.StringIO()
    out.write(",".join(header(history.columns, n_dof, w_unit)) + "\n")
    for name, rows in tables.items():
        q = rows[:, 1 : 1 + n_dof]
        body = np.hstack((rows[:, :1] - start, rows[:, :1], q, wrap(q), rows[:, 1 + n_dof :]))
        label = labels.get(name, name).replace(",", ";")
        for row in body:
            out.write(f"{name},{label}," + ",".join(f"{x:.9g}" for x in row) + "\n")
    return out.getvalue().encode()
