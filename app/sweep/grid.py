"""The gain axes of a sweep: which gains can be swept, their units, and log-spaced values around the current ones.

A gain is read from and written into ``fi_core.SimulationParams`` by name (:data:`GAINS`); ``alpha_f`` lives in
the obstacle (``params.obstacle.alpha``). Whether fi_core takes a gain per robot over a batch (a (B,) array) is
asked of fi_core itself (:func:`is_per_element`); the engine runs one batch per value of any swept gain that
is not.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from dataclasses import dataclass

import numpy as np

import fi_core as fc
from fi_core.obstacle import ALPHA_MAX
from fi_core.validation import check_array, check_choice, check_scalar

MAX_POINTS = 64
"""Largest number of values on one axis (a 64 x 64 grid at most)."""
MAX_AXES = 6
"""Most gains swept at once."""
MAX_CELLS = 1_000_000
"""Most cells of one grid (10⁶: hours on one machine, minutes on a cluster; see docs/sweep.md)."""
DEFAULT_SHAPE = (12, 12)
"""Default (values of x, values of y)."""
DEFAULT_SPAN = 100.0
"""Default axis range: from current / span to current x span (clipped to the gain's valid range)."""


@dataclass(frozen=True)
class GainSpec:
    """A sweepable gain: its label, valid range and what it needs to have an effect."""

    name: str
    """Name on the command line and in the CSV, e.g. "lambda_p"."""
    label: str
    """Symbol for figures, e.g. "Λ_p"."""
    low: float
    """Smallest valid value (excluded: a log-spaced axis is positive)."""
    high: float
    """Largest valid value (included)."""
    needs: str
    """What the scenario needs for this gain to matter: "fi", "dls", "pose", "obstacle" or ""."""


GAINS: dict[str, GainSpec] = {
    "gamma": GainSpec("gamma", "Γ", 0.0, fc.GAMMA_MAX, "fi"),
    "lambda_p": GainSpec("lambda_p", "Λ_p", 0.0, fc.LAMBDA_MAX, ""),
    "lambda_o": GainSpec("lambda_o", "Λ_o", 0.0, fc.LAMBDA_MAX, "pose"),
    "alpha_f": GainSpec("alpha_f", "α_f", 0.0, ALPHA_MAX, "obstacle"),
    "dls_delta": GainSpec("dls_delta", "DLS δ", 0.0, 1e12, "dls"),
    "dls_w0": GainSpec("dls_w0", "DLS w0", 0.0, 1e12, "dls"),
}
"""Every gain a sweep can vary: Γ, Λ_p, Λ_o, α_f, DLS δ and w0."""


def _superscript(k: int) -> str:
    return {1: "", 2: "²", 3: "³"}.get(k, f"^{k}")


def gain_unit(name: str, params: fc.SimulationParams) -> str:
    """SI unit of a gain for a given task.

    Γ: 1/(s·m²) (Theta has units rad/m against K's m/rad position rows; the orientation rows of the pose
    task are dimensionless, so there Γ acts as 1/s); Λ: 1/s; δ: m²; w0: m^k for k position rows (m³ for a
    3-D position or pose task, m² planar); α_f: dimensionless (it scales the objective f, eq. 36).
    """
    check_choice("gain", name, tuple(GAINS))
    if name == "gamma":
        return "1/(s·m²)"
    if name in ("lambda_p", "lambda_o"):
        return "1/s"
    if name == "dls_delta":
        return "m²"
    if name == "dls_w0":
        rows = 3 if params.task == "pose" else len(params.position_axes)
        return "m" + _superscript(rows)
    return "1"


def get_gain(params: fc.SimulationParams, name: str) -> float:
    """The current scalar value of a gain.

    Raises:
        fi_core.InvalidParameterError: unknown gain, a matrix Γ, or α_f without an obstacle.
    """
    check_choice("gain", name, tuple(GAINS))
    if name == "alpha_f":
        if params.obstacle is None:
            raise fc.InvalidParameterError("gain", name, "a gain of this scenario (it has no obstacle)")
        return float(params.obstacle.alpha)
    value = getattr(params, name)
    if np.ndim(value) != 0:
        raise fc.InvalidParameterError(name, value, "a scalar current value to sweep around")
    return float(value)


def with_gain(params: fc.SimulationParams, name: str, value: float | np.ndarray) -> fc.SimulationParams:
    """A copy of ``params`` with one gain set (a scalar, or a (B,) array over a batch where fi_core takes it)."""
    check_choice("gain", name, tuple(GAINS))
    if name == "alpha_f":
        return params.replace(obstacle=dataclasses.replace(params.obstacle, alpha=value))
    return params.replace(**{name: value})


@functools.cache
def is_per_element(name: str) -> bool:
    """Whether fi_core accepts this gain as a (B,) array, one value per robot of a batch.

    Asked of fi_core by building parameters with a 2-element array (cheap, once per gain): the sweep works
    with any fi_core, merging the per-element gains in as they land.
    """
    check_choice("gain", name, tuple(GAINS))
    values = np.array([1.0, 2.0])
    try:
        if name == "alpha_f":
            fc.Obstacle(np.zeros(3), alpha=values)
        else:
            fc.SimulationParams(**{name: values})
    except fc.FiError:
        return False
    return True


def check_relevant(name: str, params: fc.SimulationParams) -> None:
    """Raise unless the gain changes the closed loop of these parameters (e.g. δ needs method "dls").

    Raises:
        fi_core.InvalidParameterError: unknown gain, or one the scenario does not use (lists those it uses).
    """
    check_choice("gain", name, tuple(GAINS))
    if not _uses(GAINS[name].needs, params):
        used = ", ".join(n for n, spec in GAINS.items() if _uses(spec.needs, params))
        why = {"fi": "method 'fi'", "dls": "method 'dls'", "pose": "the pose task", "obstacle": "an obstacle"}
        raise fc.InvalidParameterError(
            "gain", name, f"one this scenario uses: {used} ({name} needs {why[GAINS[name].needs]})"
        )


def _uses(needs: str, params: fc.SimulationParams) -> bool:
    if needs in ("fi", "dls"):
        return params.method == needs
    if needs == "pose":
        return params.task == "pose"
    if needs == "obstacle":
        return params.obstacle is not None
    return True


@dataclass(frozen=True, eq=False)  # array field: compare by identity
class GainAxis:
    """One axis of the grid: a gain and its values."""

    name: str
    """A key of :data:`GAINS`."""
    values: np.ndarray
    """(N,) strictly increasing values inside the gain's valid range, in the gain's unit."""
    current: float
    """The scenario's value (marked on the figures)."""
    unit: str
    """SI unit (:func:`gain_unit`)."""

    def __post_init__(self) -> None:
        check_choice("gain", self.name, tuple(GAINS))
        spec = GAINS[self.name]
        values = check_array(f"{self.name} values", self.values)
        if values.ndim != 1 or not 1 <= values.size <= MAX_POINTS:
            raise fc.InvalidParameterError(
                f"{self.name} values", values.shape, f"a 1-D array of 1 to {MAX_POINTS} values"
            )
        if np.any(values <= spec.low) or np.any(values > spec.high) or np.any(np.diff(values) <= 0):
            raise fc.InvalidParameterError(
                f"{self.name} values", values, f"strictly increasing values in ({spec.low:g}, {spec.high:g}]"
            )
        values.setflags(write=False)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "current", check_scalar(f"current {self.name}", self.current))

    @property
    def label(self) -> str:
        """E.g. "Γ [1/(s·m²)]"."""
        return f"{GAINS[self.name].label} [{self.unit}]"


@dataclass(frozen=True, init=False)
class Grid:
    """Two or more gain axes (``Grid(x, y, *others)``), each a different gain.

    Per-cell arrays have shape :attr:`shape` = (n_last, ..., n_y, n_x): the first axis varies fastest, so a
    2-D grid's arrays are (ny, nx) with cell (iy, ix) at gains ``x.values[ix]``, ``y.values[iy]``. Flat cell
    indices are C-order over that shape.
    """

    axes: tuple[GainAxis, ...]
    """(x, y, ...): the first two are the heat map's axes, the others its small multiples."""

    def __init__(self, *axes: GainAxis) -> None:
        if not 2 <= len(axes) <= MAX_AXES or not all(isinstance(a, GainAxis) for a in axes):
            raise fc.InvalidParameterError("grid axes", axes, f"2 to {MAX_AXES} GainAxis")
        names = [a.name for a in axes]
        if len(set(names)) != len(names):
            raise fc.InvalidParameterError("grid axes", tuple(names), "different gains on every axis")
        size = math.prod(len(a.values) for a in axes)
        if size > MAX_CELLS:
            raise fc.InvalidParameterError("grid size", size, f"at most {MAX_CELLS} cells")
        object.__setattr__(self, "axes", tuple(axes))

    @property
    def x(self) -> GainAxis:
        return self.axes[0]

    @property
    def y(self) -> GainAxis:
        return self.axes[1]

    @property
    def shape(self) -> tuple[int, ...]:
        """(n_last, ..., ny, nx): the shape of every per-cell array."""
        return tuple(len(a.values) for a in reversed(self.axes))

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def axis_indices(self, cells: np.ndarray) -> list[np.ndarray]:
        """Per axis (x first), the value index of every flat cell index in ``cells`` ((B,) ints each)."""
        return list(reversed(np.unravel_index(np.asarray(cells, dtype=np.int64), self.shape)))

    def gains_at(self, cell: tuple[int, ...]) -> dict[str, float]:
        """``{gain: value}`` of one cell, given as an index tuple in :attr:`shape` order (..., iy, ix)."""
        return {a.name: float(a.values[i]) for a, i in zip(self.axes, reversed(cell), strict=True)}

    def edge_hint(self, cell: tuple[int, ...]) -> str | None:
        """A one-line hint when ``cell`` (:attr:`shape` order) lies on the grid's edge along some axis of 2 or
        more values, where the best cell may be the edge of the range rather than an optimum; else None."""
        hints = []
        for axis, i in zip(self.axes, reversed(cell), strict=True):
            last = len(axis.values) - 1
            if last >= 1 and i in (0, last):
                side = "below" if i == 0 else "beyond"
                hints.append(f"{GAINS[axis.name].label} = {axis.values[i]:.3g}: the optimum may lie {side} it")
        if not hints:
            return None
        return "the best cell is on the grid's edge (" + "; ".join(hints) + "): extend the range"


_NUMBER = r"[-+]?(?:\d{1,20}(?:\.\d{0,20})?|\.\d{1,20})(?:[eE][-+]?\d{1,3})?"
_RANGE = re.compile(rf"({_NUMBER}):({_NUMBER}):(\d{{1,3}})(?::(log|lin))?")
_LIST = re.compile(rf"{_NUMBER}(?:,{_NUMBER}){{0,{MAX_POINTS - 1}}}")


def parse_axis(text: str, params: fc.SimulationParams) -> GainAxis:
    """``--axis`` text -> a :class:`GainAxis` for a scenario with ``params``.

    ``NAME=LOW:HIGH:N[:log|lin]`` (N values from LOW to HIGH, log-spaced by default) or ``NAME=V1,V2,...``
    (strictly increasing), values in the gain's unit and valid range.

    Raises:
        fi_core.InvalidParameterError: malformed text, an unknown gain or one the scenario does not use, a bad
            count or range (the message names the axis and the valid forms).
    """
    text = str(text)
    shown = text if len(text) <= 60 else text[:57] + "..."
    form = f"NAME=LOW:HIGH:N[:log|lin] or NAME=V1,V2,... with N in [1, {MAX_POINTS}], e.g. gamma=1e2:1e6:12:log"
    name, sep, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    if not sep:
        raise fc.InvalidParameterError("axis", shown, form)
    check_choice("gain", name, tuple(GAINS))
    check_relevant(name, params)
    gain = GAINS[name]
    match = _RANGE.fullmatch(spec)
    if match:
        low, high, points = float(match.group(1)), float(match.group(2)), int(match.group(3))
        if not 1 <= points <= MAX_POINTS or (points == 1 and low != high) or (points > 1 and not low < high):
            raise fc.InvalidParameterError(
                "axis", shown, f"LOW < HIGH and N in [2, {MAX_POINTS}] (or LOW = HIGH, N = 1)"
            )
        if match.group(4) == "lin":
            values = np.linspace(low, high, points)
        else:
            if low <= 0:
                raise fc.InvalidParameterError("axis", shown, "a log axis with LOW > 0 (or :lin)")
            values = np.geomspace(low, high, points)
            values[[0, -1]] = low, high  # exactly the ends the user wrote
    elif _LIST.fullmatch(spec):
        values = np.array([float(v) for v in spec.split(",")])
    else:
        raise fc.InvalidParameterError("axis", shown, form)
    if not np.all(np.isfinite(values)) or np.any(values <= gain.low) or np.any(values > gain.high):
        raise fc.InvalidParameterError("axis", shown, f"{name} values in ({gain.low:g}, {gain.high:g}]")
    if np.any(np.diff(values) <= 0):
        raise fc.InvalidParameterError("axis", shown, "strictly increasing values")
    return GainAxis(name, values, get_gain(params, name), gain_unit(name, params))


def log_axis(name: str, current: float, points: int, span: float = DEFAULT_SPAN) -> np.ndarray:
    """(points,) log-spaced values from current / span to current x span, clipped to the gain's range.

    The current value is the middle point when ``points`` is odd and the range is not clipped.

    Raises:
        fi_core.InvalidParameterError: points not in [1, MAX_POINTS], span not > 1, current not > 0.
    """
    spec = GAINS[check_choice("gain", name, tuple(GAINS))]
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or not 1 <= points <= MAX_POINTS:
        raise fc.InvalidParameterError(f"{name} grid points", points, f"an integer in [1, {MAX_POINTS}]")
    span = check_scalar("span", span, low=1.0, high=1e12, low_inclusive=False)
    current = check_scalar(
        f"current {name}", current, low=0.0, low_inclusive=False, high=spec.high, high_inclusive=True
    )
    if points == 1:
        return np.array([current])
    # Exponents about the current value, so that an odd axis holds it exactly (10**0 = 1).
    top = math.log10(min(current * span, spec.high) / current)
    return current * 10.0 ** np.linspace(-math.log10(span), top, int(points))


def make_grid(
    params: fc.SimulationParams,
    x: str = "gamma",
    y: str = "lambda_p",
    shape: tuple[int, int] = DEFAULT_SHAPE,
    span: float = DEFAULT_SPAN,
) -> Grid:
    """The default grid: two gains, ``shape = (nx, ny)`` log-spaced values each, around ``params``.

    Raises:
        fi_core.InvalidParameterError: an unknown or unused gain, the same gain twice, a bad shape or span.
    """
    for axis in (x, y):
        check_relevant(axis, params)
    if x == y:
        raise fc.InvalidParameterError("grid axes", (x, y), "two different gains")
    try:
        nx, ny = shape
    except (TypeError, ValueError):
        raise fc.InvalidParameterError("grid shape", shape, "(nx, ny)") from None
    axes = []
    for name, n in ((x, nx), (y, ny)):
        current = get_gain(params, name)
        axes.append(GainAxis(name, log_axis(name, current, n, span), current, gain_unit(name, params)))
    return Grid(axes[0], axes[1])
