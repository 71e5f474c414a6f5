"""The filtered inverse (FI): a dynamic estimate Theta of the inverse of K (section 2 of the paper).

Three update laws, with ``S_r = K Theta - I_m`` (eq. 12) and ``S_l = Theta K - I_n`` (eq. 13):

* ``"right"``:     ``Theta_dot = -Gamma K^T S_r``                (eq. 14)
* ``"left"``:      ``Theta_dot = -Gamma S_l K^T``                (eq. 16)
* ``"composite"``: ``Theta_dot = -Gamma (K^T S_r + S_l K^T)``    (eq. 18)

Integration over one step with K frozen
---------------------------------------
With K constant, each law is a linear ODE in Theta whose stiffness is ``gamma * sigma_max(K)^2``. Forward
Euler is only stable for ``dt < 1 / (gamma sigma_max^2)`` (composite), which the paper's own gains break at
dt = 1 ms (Gamma = 25 I, lengths in cm: gamma sigma^2 dt ~ 100). So the default integrator solves the
ODE *exactly* for frozen K, using only matrix products (no inversion, and no SVD up to a stiffness of
1e6). With ``P = K K^T`` (or ``K^T K`` when that is smaller), ``c = gamma dt``, ``F = exp(-c P)`` and
``G = c phi1(-c P)`` (``phi1(x) = (e^x - 1) / x``), the identity ``exp(-c K^T K) = I - K^T G K`` gives, for scalar
Gamma:

* right:      ``Theta(dt) = Theta0 - K^T G (K Theta0 - I)``
* left:       ``Theta(dt) = Theta0 F + K^T G``
* composite:  ``Theta(dt) = (I - K^T G K) Theta0 F + K^T G (I + F) = Theta0 F - K^T G (K Theta0 F - I - F)``

F and G come from scaling and squaring of the augmented exponential
``exp([[-c P, 0], [c I, 0]]) = [[F, 0], [G, I]]`` (:mod:`fi_core.exact_step`): degree-8 Taylor polynomials
of ``e^x`` and ``phi1`` at the scaled step ``h = c / 2^s``, then ``s`` squarings (``M(2h) = M(h)^2``). The
scale is ``s = max(4, ceil(log2(y / 3)))`` for a bound ``y >= c sigma_max^2``: ``c ||K||_F^2`` for one
robot (the trace is free), ``||(c P)^4||_F^(1/4)`` over a batch (within a few % of ``c sigma_max^2``, where
it saves a squaring of every element), and each element's own trace under per-element gains. Scalar error
analysis of every mode ``y = c lambda`` from 1e-6 up to the bound, for every bound from 1e-6 to
``MAX_STIFFNESS``, in 80-digit arithmetic: the truncation error is below 5.2e-11 (at most ~0.13 / 2^(8s)
at s = 4; the stiff modes, ``|T_8(-x)| <= 0.09`` for ``x <= 3``,
are squashed by the squaring rather than amplified, and G of a stiff mode is exact since
``G(h) / (I - F(h)) = P^-1`` for the truncated series). In floating point the squarings also amplify the
rounding of the scaled step by 2^s, so a mode's error is that plus ~1e-16 times the bound: the conditioning
of ``exp(-c P)`` for a P known to its rounding (tests check both over the stiffness range). The cost is
about 14 + s small matrix operations per step (9 + s of them products). Past ``SVD_STIFFNESS`` (1e6) the
rounding of ``P`` itself (``~eps y`` on every mode) would let a mode of K's null space grow or decay, so
such steps take F and ``K^T G`` from the SVD of K instead (:func:`fi_core.exact_step.svd_step`): every
``F`` mode in [0, 1] by construction, a singular value within rounding of zero treated as zero, so that
with K frozen ``||Theta - Theta_inf||`` never grows and what K cannot see is kept, up to ``MAX_STIFFNESS``.
When one Euler step is accurate (``c ||K||_F^2 <= 0.05``: at most 0.13 % error on the stiffest mode for the
right and left laws, 0.53 % for the composite law, whose stiffest mode decays at ``2 gamma sigma^2``) the
``"auto"`` integrator takes that single Euler step instead (cheapest); over a batch each element decides for
itself. At the switch the step changes by that error: up to 2.5 % (right, left) and 5 % (composite) of the
stiffest mode's change over the step (rank-1 K; measured 1.7-2.9 % of the whole step's change on random 6 x 6
K). A batch element equals the single-robot step to ~1e-11 per step, not bit for bit: with a scalar gain the
batch shares one squaring count (its stiffest element's), which rounds differently.
``"euler"`` takes ``ceil(c ||K||_F^2 / 0.05)`` Euler sub-steps (cost linear in the stiffness; refused beyond
10^4 sub-steps). A matrix Gamma (SPD, n x n) does not commute with the structure above, so it always uses
Euler sub-steps sized by ``||Gamma||_2 <= ||Gamma||_inf`` (stable; refused beyond 10^4 sub-steps per
update). A 1-D gain (B,) gives each element of a batch its own scalar Gamma (one more elementwise product;
each element takes its own squarings, for its own bound ``c_b ||K_b||_F^2``).

Every function accepts leading batch axes: K (..., m, n), Theta (..., n, m).
"""

from __future__ import annotations

import math

import numpy as np

from fi_core.exact_step import SVD_STIFFNESS, exact_batch, exact_single, eye, svd_step
from fi_core.exceptions import InvalidParameterError, NumericalError, ShapeError
from fi_core.validation import check_array, check_choice, check_gain, check_scalar

LAWS = ("composite", "right", "left")
INTEGRATORS = ("auto", "exact", "euler")
GAMMA_MAX = 1e12
"""Largest update gain accepted (any unit); the exact integrator's cost grows only with its log."""
EULER_THRESHOLD = 0.05
"""Stiffness ``gamma dt ||K||_F^2`` up to which one Euler step is used (its error on the stiffest mode is
then at most 0.13 % for the right and left laws and 0.53 % for the composite one; see the module docstring
for the jump at the switch)."""
MAX_STIFFNESS = 1e20
"""Largest ``gamma dt ||K||_F^2`` integrated (the app's sliders reach ~1e18); stiffer steps are refused with
a message (such a stiffness is a units mistake: every mode of every K the demo meets is then converged in
1e-20 s). Up to it the SVD step is stable and keeps the null space (tests/test_exact_step.py)."""
MAX_EULER_SUBSTEPS = 10_000
"""Euler sub-steps allowed per update (matrix gains, or ``integrator="euler"``) before refusing."""


_NORM2_SAFE = 1e160
"""The object API checks the result of every update for NaN/inf, except one Euler step that provably has
none: Theta was finite, K is (its ``y = gamma dt ||K||_F^2`` is finite), and with ``||Theta||_F^2`` and
``||K||_F^2`` both below this no intermediate of the step exceeds ~1e253 (Gamma <= 1e12), far from overflow
(1.8e308): the check only has to hold within orders of magnitude, which also covers rounding. One Euler
step of any law gives ``||Theta'|| <= (1 + 2y) ||Theta|| + 2 sqrt(gamma dt y)`` (with ``||K^T K Theta|| <=
||K||_F^2 ||Theta||``), so for ``y <= 0.05``: ``||Theta'||^2 <= 1.5 ||Theta||^2 + 50 gamma dt y``. The bound
is kept from step to step; once it passes this limit a full check resets it to the true value, after about
``log_1.5(1e160 / ||Theta||_F^2)`` steps (~900 for ``||Theta|| ~ 1``; never while Theta and K stay 0)."""
_NORM2_GROWTH, _NORM2_FROM_CY = 1.5, 50.0

_NDARRAY, _FLOAT = np.ndarray, np.dtype(np.float64)  # identity checks: anything else takes the general path


def theta_dot(theta: np.ndarray, K: np.ndarray, gamma: float | np.ndarray, law: str = "composite") -> np.ndarray:
    """Right-hand side of the FI update law, exactly as in the paper.

    Args:
        theta: (..., n, m) current estimate Theta.
        K: (..., m, n) matrix to invert (the Jacobian).
        gamma: Positive scalar or (n, n) SPD update gain Gamma.
        law: "composite" (eq. 18), "right" (eq. 14) or "left" (eq. 16).

    Returns:
        (..., n, m) time derivative of Theta.
    """
    check_choice("law", law, LAWS)
    return _theta_dot(np.asarray(theta, dtype=float), np.asarray(K, dtype=float), gamma, law)


def _is_matrix(gamma: float | np.ndarray) -> bool:
    return isinstance(gamma, np.ndarray) and gamma.ndim == 2


def _theta_dot(theta: np.ndarray, K: np.ndarray, gamma: float | np.ndarray, law: str) -> np.ndarray:
    Kt = K.swapaxes(-1, -2)
    if K.ndim == 2 and theta.ndim == 2:  # ndarray.dot: far less call overhead than @ on small matrices
        if law == "right":
            term = Kt.dot(K.dot(theta)) - Kt  # K^T S_r = K^T (K Theta - I)
        elif law == "left":
            term = theta.dot(K.dot(Kt)) - Kt  # S_l K^T = (Theta K - I) K^T
        else:
            term = Kt.dot(K.dot(theta)) + theta.dot(K.dot(Kt)) - 2.0 * Kt  # K^T S_r + S_l K^T
    elif law == "right":
        term = Kt @ (K @ theta) - Kt
    elif law == "left":
        term = theta @ (K @ Kt) - Kt
    else:
        term = Kt @ (K @ theta) + theta @ (K @ Kt) - 2.0 * Kt
    return -(gamma @ term if _is_matrix(gamma) else gamma * term)


def _gain_array(gamma: np.ndarray, batch: tuple[int, ...]) -> np.ndarray:
    # Per-element scalar gains (B,) over the leading batch axis of K (..., m, n).
    if not batch or gamma.shape[0] != batch[0]:
        raise ShapeError("gamma", gamma.shape, f"({batch[0] if batch else 'B'},) over the batch axis of K {batch}")
    return gamma.reshape(gamma.shape + (1,) * (len(batch) - 1))


def integrate_theta(
    theta: np.ndarray,
    K: np.ndarray,
    gamma: float | np.ndarray,
    dt: float,
    law: str = "composite",
    integrator: str = "auto",
) -> np.ndarray:
    """Advance Theta by ``dt`` with K frozen, stably for every gain and step (see the module docstring).

    Args:
        theta: (..., n, m) estimate at the start of the step.
        K: (..., m, n) matrix, held constant over the step.
        gamma: The update gain (validated by the caller, e.g. :class:`FilteredInverse`): a positive scalar
            (Gamma = gamma I), an (n, n) SPD matrix, or a 1-D array (B,) of positive scalars, one per
            element of the leading batch axis of K (B, ..., m, n) (a gain sweep).
        dt: Step, seconds (> 0).
        law: "composite", "right" or "left".
        integrator: "auto", "exact" or "euler".

    Returns:
        (..., n, m) Theta at the end of the step (a new array).

    Raises:
        InvalidParameterError: unknown law or integrator; a stiffness beyond ``MAX_STIFFNESS``, or Euler
            sub-steps beyond ``MAX_EULER_SUBSTEPS``; a dt for which ``gamma dt`` overflows; NaN/inf in the K
            of one robot (a batch with scalar or per-element gains leaves a NaN element its own, NaN).
            ShapeError: per-element gains not matching K's batch.
    """
    if law not in LAWS:
        check_choice("law", law, LAWS)
    if integrator not in INTEGRATORS:
        check_choice("integrator", integrator, INTEGRATORS)
    if type(gamma) is float and type(K) is _NDARRAY and K.dtype is _FLOAT and K.ndim == 2:  # the hot case
        if type(theta) is _NDARRAY and theta.dtype is _FLOAT and theta.ndim == 2:
            return integrate_scalar_single(theta, K, gamma, dt, law, integrator)
    K = np.asarray(K, dtype=float)
    theta = np.asarray(theta, dtype=float)
    single = K.ndim == 2 and theta.ndim == 2
    if single and not isinstance(gamma, np.ndarray):
        return integrate_scalar_single(theta, K, float(gamma), dt, law, integrator)
    # ||K||_F^2 >= sigma_max^2: a cheap, safe bound on the stiffness (the largest over a batch).
    bound = float(np.vdot(K, K)) if single else np.einsum("...ij,...ij->...", K, K)
    if _is_matrix(gamma):
        return _matrix_gain(theta, K, gamma, dt, law, float(np.max(bound, initial=0.0)))
    if isinstance(gamma, np.ndarray) and gamma.ndim == 1:  # per-element gains over the batch
        gamma = _gain_array(gamma, K.shape[:-2])
        c = gamma * dt
        y_each = c * bound
        y = float(np.fmax.reduce(y_each, axis=None, initial=0.0))  # fmax: a NaN element stays its own
        gamma_e = gamma[..., None, None]
    else:
        c = float(gamma) * dt
        y = c * float(np.fmax.reduce(bound, axis=None, initial=0.0))
        y_each = None
        gamma_e = float(gamma)
    if not np.all(np.isfinite(c)):
        _refuse_step(dt)
    _check_stiffness(gamma, y)
    if integrator == "auto" and y <= EULER_THRESHOLD:
        return _euler(theta, K, gamma_e, dt, law, 1)
    if integrator == "euler":
        return _euler(theta, K, gamma_e, dt, law, _euler_substeps(integrator, y))
    exact = (
        _exact_batch(theta, K, c, y, law, y_each, bound)
        if y > SVD_STIFFNESS
        else exact_batch(theta, K, c, y, law, y_each)
    )
    if integrator == "auto":
        # Each element takes the step a single robot would take: one Euler step where its own stiffness
        # is below the threshold (so that a batch equals the robots run one by one).
        soft = c * bound <= EULER_THRESHOLD  # (...)
        if np.any(soft):
            exact = np.where(soft[..., None, None], _euler(theta, K, gamma_e, dt, law, 1), exact)
    return exact


def _exact_batch(theta, K, c, y: float, law: str, y_each, bound) -> np.ndarray:
    # A batch with elements past SVD_STIFFNESS: those take the SVD step, the others the squaring one, whose
    # common squarings then follow the bound of the others only (y: the largest of the batch; bound (...):
    # each element's ||K||_F^2).
    y_all = c * bound
    batch = np.broadcast_shapes(theta.shape[:-2], K.shape[:-2], np.shape(y_all))
    theta = np.broadcast_to(theta, batch + theta.shape[-2:])
    K = np.broadcast_to(K, batch + K.shape[-2:])
    y_all = np.broadcast_to(y_all, batch)
    stiff = y_all > SVD_STIFFNESS  # False for a NaN element: it stays on the squaring path, its own NaN
    c_all = np.broadcast_to(c, batch) if isinstance(c, np.ndarray) else c
    out = np.empty(batch + theta.shape[-2:])
    out[stiff] = svd_step(theta[stiff], K[stiff], c_all[stiff] if isinstance(c, np.ndarray) else c, law)
    soft = ~stiff
    if np.any(soft):
        y_soft = float(np.fmax.reduce(y_all[soft], initial=0.0))
        y_each_soft = None if y_each is None else np.broadcast_to(y_each, batch)[soft]
        c_soft = c_all[soft] if isinstance(c, np.ndarray) else c
        out[soft] = exact_batch(theta[soft], K[soft], c_soft, y_soft, law, y_each_soft)
    return out


def integrate_scalar_single(
    theta: np.ndarray, K: np.ndarray, gamma: float, dt: float, law: str, integrator: str
) -> np.ndarray:
    """:func:`integrate_theta` for one robot and a scalar gain, with no argument checks (the hot loop's path).

    Args:
        theta: (n, m) float array. K: (m, n) float array. gamma: > 0. dt: > 0. law, integrator: valid names.
    """
    c = gamma * dt
    flat = K.ravel("K")  # a view whatever K's memory order (np.vdot would copy a Fortran-ordered K)
    y = c * float(flat.dot(flat))  # ||K||_F^2 >= sigma_max^2: a cheap, safe bound on the stiffness
    if y <= EULER_THRESHOLD and integrator == "auto":
        return _euler_once(theta, K, gamma, dt, law)
    return _stiff_single(theta, K, gamma, dt, y, law, integrator)


def _euler_once(theta: np.ndarray, K: np.ndarray, gamma: float, dt: float, law: str) -> np.ndarray:
    # One Euler step, Theta - gamma dt (the law's term), for one robot and a scalar gain.
    if law == "composite":  # K^T S_r + S_l K^T, eq. (18)
        Kt = K.T
        S_r = K.dot(theta) - eye(K.shape[0])
        S_l = theta.dot(K) - eye(K.shape[1])
        return theta - (gamma * dt) * (Kt.dot(S_r) + S_l.dot(Kt))
    return theta + dt * _theta_dot(theta, K, gamma, law)


def _stiff_single(theta, K, gamma: float, dt: float, y: float, law: str, integrator: str) -> np.ndarray:
    # Past one Euler step, for one robot and a scalar gain: y = gamma dt ||K||_F^2 (NaN or inf for a bad K).
    if not y <= MAX_STIFFNESS:  # too stiff, or NaN / inf somewhere in K (y is then NaN or inf)
        if not np.all(np.isfinite(K)):
            raise InvalidParameterError("K", K, "finite values (no NaN or inf)")
        if not math.isfinite(gamma * dt):
            _refuse_step(dt)
        _check_stiffness(gamma, y)
    if integrator == "euler":
        return _euler(theta, K, gamma, dt, law, _euler_substeps(integrator, y))
    return exact_single(theta, K, gamma * dt, y, law)


def _refuse_step(dt) -> None:
    raise InvalidParameterError("dt", dt, "a step for which gamma dt is finite (gamma dt overflows)")


def _check_stiffness(gamma, y: float) -> None:
    if y > MAX_STIFFNESS:
        raise InvalidParameterError(
            "gamma",
            gamma,
            f"gamma dt ||K||_F^2 <= {MAX_STIFFNESS:g} (here {y:.3g}): lower Gamma, or the gains that make "
            "K this large (e.g. the obstacle gain alpha_f)",
        )


def _euler_substeps(integrator: str, y: float) -> int:
    need = y / EULER_THRESHOLD  # y is finite here (NaN elements of a batch are left out of it)
    if not need <= MAX_EULER_SUBSTEPS:
        raise InvalidParameterError(
            "integrator", integrator, f"'exact' or 'auto' at this stiffness (gamma dt ||K||_F^2 = {y:.3g})"
        )
    return math.ceil(need)


def _matrix_gain(theta, K, gamma, dt, law, bound):
    gnorm = float(np.max(np.sum(np.abs(gamma), axis=-1)))  # ||Gamma||_2 <= ||Gamma||_inf
    need = 2.0 * gnorm * dt * bound
    if need != need:  # NaN: a NaN in K (inf dt is refused below)
        raise InvalidParameterError("K", K, "finite values (no NaN or inf)")
    if not need <= MAX_EULER_SUBSTEPS:
        raise InvalidParameterError(
            "gamma",
            gamma,
            f"a matrix gain with ||Gamma|| dt ||K||_F^2 <= {MAX_EULER_SUBSTEPS // 2} (here "
            f"{need / 2.0:.3g}; matrix gains use Euler sub-steps), "
            "or a scalar gain (exact at any stiffness)",
        )
    return _euler(theta, K, gamma, dt, law, math.ceil(need))


def _euler(theta, K, gamma, dt, law, n_sub):
    n_sub = max(1, int(n_sub))
    h = dt / n_sub
    for _ in range(n_sub):
        theta = theta + h * _theta_dot(theta, K, gamma, law)
    return theta


def _fro(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(x * x, axis=(-2, -1)))


def right_residual(theta: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``||K Theta - I_m||_F`` (norm of S_r, eq. 12), shape (...)."""
    return _fro(np.asarray(K) @ theta - np.eye(np.shape(K)[-2]))


def left_residual(theta: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``||Theta K - I_n||_F`` (norm of S_l, eq. 13), shape (...)."""
    return _fro(np.asarray(theta) @ K - np.eye(np.shape(K)[-1]))


class FilteredInverse:
    """Stateful FI estimator of the (pseudo-)inverse of an m x n matrix.

    Args:
        n: Columns of K (joints).
        m: Rows of K (task dimension).
        gamma: Update gain Gamma: positive scalar (Gamma = gamma I) or (n, n) SPD matrix, in (0, 1e12].
        law: "composite" (eq. 18, default), "right" (eq. 14) or "left" (eq. 16).
        theta0: (n, m) or (..., n, m) initial estimate; zeros by default (the paper's Theta(0) = 0).
        integrator: "auto" (default), "exact" or "euler"; see the module docstring.

    Raises:
        InvalidParameterError: bad sizes, gain, law or integrator; ShapeError: theta0 of the wrong shape.
    """

    def __init__(
        self,
        n: int,
        m: int,
        gamma: float | np.ndarray,
        law: str = "composite",
        theta0: np.ndarray | None = None,
        integrator: str = "auto",
    ) -> None:
        for name, value in (("n", n), ("m", m)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise InvalidParameterError(name, value, "a positive integer")
        self.n, self.m = int(n), int(m)
        self.gamma = check_gain("gamma", gamma, self.n, high=GAMMA_MAX)
        self.law = check_choice("law", law, LAWS)
        self.integrator = check_choice("integrator", integrator, INTEGRATORS)
        self.reset(theta0)

    def reset(self, theta0: np.ndarray | None = None) -> np.ndarray:
        """Set Theta to ``theta0`` (zeros when None) and return it."""
        if theta0 is None:
            self._theta = np.zeros((self.n, self.m))
        else:
            self._theta = check_array("theta0", theta0, (self.n, self.m))
        self._single = self._theta.ndim == 2 and not isinstance(self.gamma, np.ndarray)
        self._norm2 = 0.0 if theta0 is None else math.inf  # a bound on ||Theta||_F^2 (see _NORM2_SAFE)
        self._shape_K = (self.m, self.n)
        return self.theta

    @property
    def theta(self) -> np.ndarray:
        """(..., n, m) current estimate (a copy)."""
        return self._theta.copy()

    def update(self, K: np.ndarray, dt: float) -> np.ndarray:
        """Advance Theta over ``dt`` seconds with K frozen and return the new estimate.

        The returned (n, m) or (..., n, m) array is the stored estimate itself, read-only (no copy).

        Raises:
            ShapeError: K is not (..., m, n). InvalidParameterError: NaN/inf in K or a bad dt.
            NumericalError: the update produced NaN/inf (Theta is left unchanged).
        """
        if type(K) is _NDARRAY and K.dtype is _FLOAT and K.shape == self._shape_K and self._single:
            # The hot case (one float64 K of the right shape, a scalar gain): identity and tuple checks only.
            if type(dt) is not float or not 0.0 < dt < math.inf:
                dt = check_scalar("dt", dt, low=0.0, low_inclusive=False)
            gamma = self.gamma
            c = gamma * dt
            flat = K.ravel("K")
            k2 = float(flat.dot(flat))  # ||K||_F^2
            y = c * k2  # as in integrate_scalar_single: NaN or inf for a bad K
            if y <= EULER_THRESHOLD and self.integrator == "auto":
                new = _euler_once(self._theta, K, gamma, dt, self.law)
                norm2 = self._norm2 * _NORM2_GROWTH + _NORM2_FROM_CY * c * y
                if norm2 <= _NORM2_SAFE and k2 <= _NORM2_SAFE:  # no product could overflow: finite
                    new.setflags(write=False)
                    self._theta, self._norm2 = new, norm2
                    return new
            else:
                new = _stiff_single(self._theta, K, gamma, dt, y, self.law, self.integrator)
        else:
            new = self._update_general(K, dt)
        # One product over the result (cheaper than .sum()): a NaN or inf produced by the update lands there
        # (as does an overflow of the squares, which the full check below then tells apart).
        flat = new.ravel("K")
        norm2 = float(flat.dot(flat))
        if not math.isfinite(norm2) and not np.all(np.isfinite(new)):
            if not np.all(np.isfinite(K)):
                raise InvalidParameterError("K", K, "finite values (no NaN or inf)")
            raise NumericalError("the FI update produced non-finite values; Theta was left unchanged")
        new.setflags(write=False)  # returned without a copy: nobody can change the stored estimate
        self._theta, self._norm2 = new, norm2
        if new.ndim != 2:  # a batch of K made one estimate many: the single-robot path no longer applies
            self._single = False
        return new

    def _update_general(self, K, dt: float) -> np.ndarray:
        # Any K (array-like, batched, another dtype), a matrix or per-element gain: full checks.
        if type(K) is not np.ndarray or K.dtype != np.float64:
            K = np.asarray(K, dtype=float)
        if K.shape != self._shape_K and K.shape[-2:] != self._shape_K:  # the first test: no slice
            raise ShapeError("K", K.shape, f"(..., {self.m}, {self.n})")
        lead = self._theta.shape[:-2]
        if K.ndim > 2 and K.shape[:-2] != lead:
            try:
                np.broadcast_shapes(K.shape[:-2], lead)
            except ValueError:
                raise ShapeError(
                    "K",
                    K.shape,
                    f"(..., {self.m}, {self.n}) with leading axes that broadcast with the estimate's {lead}",
                ) from None
        if type(dt) is not float or not 0.0 < dt < math.inf:
            dt = check_scalar("dt", dt, low=0.0, low_inclusive=False)
        return integrate_theta(self._theta, K, self.gamma, dt, self.law, self.integrator)

    def right_residual(self, K: np.ndarray) -> np.ndarray:
        """``||K Theta - I_m||_F`` for the current Theta."""
        return right_residual(self._theta, K)

    def left_residual(self, K: np.ndarray) -> np.ndarray:
        """``||Theta K - I_n||_F`` for the current Theta."""
        return left_residual(self._theta, K)
