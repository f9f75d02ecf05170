"""Fitting the power law ``a = c N^γ`` to measured (force, half-width) pairs (Eq. 21-26).

Three estimators, all returning a :class:`PowerLawFit` (theory §3):

- ``"plain"``: ordinary least squares of ``ln a = ln c + γ ln N`` (Eq. 21-25). It minimises
  errors in ``ln a``, so it over-weights the small patches.
- ``"weighted"``: the seed's weighted fit (Eq. 26) with ``W = diag(a_i)``: the weighted
  log-space residual ``a_i δ(ln a_i) ≈ δa_i`` approximates least squares in ``a`` itself.
  This is how Table II was obtained, and the default.
- ``"nonlinear"``: least squares in ``a`` itself (``scipy.optimize.least_squares``), started
  from the weighted fit. With a measurement error of constant size on ``a`` (the paper's
  ±0.1 mm) it is the maximum-likelihood estimate under Gaussian noise.

Standard errors come from the usual linearised covariance ``s² (JᵀJ)⁻¹`` with
``s² = (weighted) residual sum of squares / (n - 2)``; confidence intervals use Student's t
with ``n - 2`` degrees of freedom. For the two log-space methods, ``ln c`` is the fitted
parameter: the interval for ``c`` is ``exp(ln c ± t·se(ln c))`` (asymmetric, always > 0) and
``c_stderr = c · se(ln c)`` (delta method). Errors in ``N`` are ignored (the paper's ±0.01 N
is negligible beside ±0.1 mm on a patch of a few mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize, stats

from grasp import plausibility
from grasp.contact.power_law import GAMMA_MAX, PowerLaw, check_shape
from grasp.errors import SolverError, UnknownNameError, ValidationError

#: Fit methods accepted by :func:`fit_power_law`.
METHODS: tuple[str, ...] = ("plain", "weighted", "nonlinear")

#: Confidence level of :attr:`PowerLawFit.c_ci` and :attr:`PowerLawFit.gamma_ci`.
CONFIDENCE = 0.95


@dataclass(frozen=True)
class PowerLawFit:
    """Result of :func:`fit_power_law`: ``a = c N^γ`` with its uncertainties.

    Attributes:
        c: Fitted coefficient [m·N^-γ] (Table II lists it in mm·N^-γ: see :attr:`c_mm`).
        gamma: Fitted exponent γ (dimensionless).
        c_stderr: Standard error of ``c`` [m·N^-γ].
        gamma_stderr: Standard error of ``γ``.
        c_ci: 95 % confidence interval ``(low, high)`` of ``c`` [m·N^-γ].
        gamma_ci: 95 % confidence interval ``(low, high)`` of ``γ``.
        r_squared: Coefficient of determination of the fitted curve in ``a`` (not ``ln a``):
            ``1 - Σ(a_i - c N_i^γ)² / Σ(a_i - mean a)²``.
        residuals: ``a_i - c N_i^γ`` for each point [m], in input order.
        method: ``"plain"``, ``"weighted"`` or ``"nonlinear"``.
        n_points: Number of (N, a) pairs.
        shape: Fingertip shape the data were measured on, or None.
        warning: A message if γ is outside the theory's range for ``shape`` (Eq. 1, Eq. 20;
            [0, 1/2] when no shape is given) or the data look wrong (implausible sizes,
            γ ≤ 0, residuals larger than the data), else None. The fit is kept either way.
        covariance: 2×2 covariance of ``(c, γ)`` [(m·N^-γ)², m·N^-γ, 1].
        forces: The fitted normal forces [N].
        half_widths: The fitted half-widths [m].
    """

    c: float
    gamma: float
    c_stderr: float
    gamma_stderr: float
    c_ci: tuple[float, float]
    gamma_ci: tuple[float, float]
    r_squared: float
    residuals: NDArray[np.float64] = field(repr=False, compare=False)
    method: str
    n_points: int
    shape: str | None = None
    warning: str | None = None
    covariance: NDArray[np.float64] = field(default=None, repr=False, compare=False)  # type: ignore[assignment]
    forces: NDArray[np.float64] = field(default=None, repr=False, compare=False)  # type: ignore[assignment]
    half_widths: NDArray[np.float64] = field(default=None, repr=False, compare=False)  # type: ignore[assignment]

    @property
    def c_mm(self) -> float:
        """Fitted coefficient in mm·N^-γ, the unit of the seed's Table II."""
        return self.c * 1e3

    @property
    def residual_norm(self) -> float:
        """Euclidean norm of :attr:`residuals` [m]; the nonlinear fit minimises it."""
        return float(np.linalg.norm(self.residuals))

    @property
    def rms(self) -> float:
        """Root-mean-square residual in ``a`` [m]."""
        return self.residual_norm / math.sqrt(self.n_points)

    @property
    def law(self) -> PowerLaw:
        """The fitted law as a :class:`PowerLaw` (with :attr:`shape` if given).

        Raises:
            ValidationError: γ is outside the range a PowerLaw accepts (see :attr:`warning`).
        """
        return PowerLaw(self.c, self.gamma, self.shape)

    def predict(self, N: ArrayLike) -> Any:
        """Half-width ``c N^γ`` [m] of the fitted curve at forces ``N`` [N] (N ≥ 0)."""
        arr = np.asarray(N, dtype=float)
        if not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
            raise ValidationError("N", N, "finite normal forces >= 0 N")
        out = self.c * np.power(arr, self.gamma)
        return float(out) if out.ndim == 0 else out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (SI units, plus ``c_mm`` in mm·N^-γ)."""
        return {
            "method": self.method,
            "shape": self.shape,
            "n_points": self.n_points,
            "c": self.c,
            "c_mm": self.c_mm,
            "c_stderr": self.c_stderr,
            "c_stderr_mm": self.c_stderr * 1e3,
            "c_ci": list(self.c_ci),
            "c_ci_mm": [v * 1e3 for v in self.c_ci],
            "gamma": self.gamma,
            "gamma_stderr": self.gamma_stderr,
            "gamma_ci": list(self.gamma_ci),
            "r_squared": self.r_squared,
            "rms_residual": self.rms,
            "residuals": [float(r) for r in self.residuals],
            "confidence": CONFIDENCE,
            "warning": self.warning,
        }


def _as_data(name: str, value: ArrayLike, unit: str) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValidationError(name, value, f"a sequence of numbers in {unit}") from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    elif arr.ndim > 1:
        arr = np.squeeze(arr)
    if arr.ndim != 1:
        raise ValidationError(name, value, f"a one-dimensional sequence in {unit}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise ValidationError(f"{name}[{i}]", float(arr[i]), f"a finite number in {unit}")
    bad = np.flatnonzero(arr <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise ValidationError(
            f"{name}[{i}]", float(arr[i]), f"a number > 0 {unit} (the fit works on its log)"
        )
    return arr


def _validate(N: ArrayLike, a: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    N_arr = _as_data("N", N, "N")
    a_arr = _as_data("a", a, "m")
    if N_arr.size != a_arr.size:
        raise ValidationError("len(a)", a_arr.size, f"as many half-widths as forces ({N_arr.size})")
    if N_arr.size < 3:
        raise ValidationError(
            "number of points", N_arr.size, "at least 3 (N, a) pairs to fit 2 parameters"
        )
    if np.ptp(N_arr) == 0.0:
        raise ValidationError(
            "N", float(N_arr[0]), "at least two distinct forces (all points have this one)"
        )
    return N_arr, a_arr


def _t_quantile(dof: int) -> float:
    return float(stats.t.ppf(0.5 + CONFIDENCE / 2.0, dof))


def _range_warning(gamma: float, shape: str | None) -> str | None:
    high = GAMMA_MAX[shape] if shape is not None else 0.5
    if 0.0 <= gamma <= high:
        return None
    where = f"a {shape}" if shape is not None else "any fingertip (hemicylinder bound)"
    return (
        f"fitted gamma = {gamma:.4g} is outside the theory's range [0, {high:.4g}] for {where} "
        "(Eq. 1, Eq. 20); check the data and units"
    )


def _log_fit(
    N: NDArray[np.float64], a: NDArray[np.float64], weights: NDArray[np.float64]
) -> tuple[float, float, NDArray[np.float64]]:
    """Weighted least squares of ``ln a = ln c + γ ln N`` (Eq. 22-26).

    Returns ``ln c``, ``γ`` and the 2×2 covariance of ``(ln c, γ)``.
    """
    A = np.column_stack([np.ones_like(N), np.log(N)])
    y = np.log(a)
    WA = weights[:, None] * A
    Wy = weights * y
    x, *_ = np.linalg.lstsq(WA, Wy, rcond=None)
    r = Wy - WA @ x
    dof = N.size - 2
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.inv(WA.T @ WA)
    return float(x[0]), float(x[1]), cov


def _nonlinear_fit(
    N: NDArray[np.float64], a: NDArray[np.float64], c0: float, gamma0: float
) -> tuple[float, float, NDArray[np.float64]]:
    """Least squares of ``c N^γ - a`` in ``(c, γ)``; returns them and their covariance."""
    logN = np.log(N)

    def residual(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return p[0] * np.exp(p[1] * logN) - a

    def jacobian(p: NDArray[np.float64]) -> NDArray[np.float64]:
        g = np.exp(p[1] * logN)
        return np.column_stack([g, p[0] * g * logN])

    res = optimize.least_squares(
        residual,
        np.array([c0, gamma0]),
        jac=jacobian,
        method="lm",
        x_scale=np.array([abs(c0) or 1.0, 1.0]),
        ftol=1e-15,
        xtol=1e-15,
        gtol=1e-15,
    )
    if res.status <= 0 or not np.all(np.isfinite(res.x)):
        raise SolverError(f"nonlinear power-law fit did not converge: {res.message}")
    c, gamma = float(res.x[0]), float(res.x[1])
    J = jacobian(res.x)
    r = residual(res.x)
    s2 = float(r @ r) / (N.size - 2)
    cov = s2 * np.linalg.pinv(J.T @ J)
    return c, gamma, cov


def fit_power_law(
    N: ArrayLike,
    a: ArrayLike,
    method: str = "weighted",
    shape: str | None = None,
    *,
    unit_hint: str = "",
) -> PowerLawFit:
    """Fit ``a = c N^γ`` (Eq. 18) to measured pairs (theory §3, Eq. 21-26 of the seed).

    Args:
        N: Normal forces [N], each > 0 (at least two distinct values).
        a: Measured half-widths (hemicylinder) or patch radii (hemisphere) [m], each > 0,
            as many as ``N`` (at least 3).
        method: ``"plain"`` (least squares in ln a, Eq. 24-25), ``"weighted"`` (Eq. 26 with
            ``W = diag(a_i)``, the default) or ``"nonlinear"`` (least squares in a, started
            from the weighted fit).
        shape: ``"hemisphere"`` or ``"hemicylinder"``, or None. It sets the theory's range
            of γ for :attr:`PowerLawFit.warning` and is passed to :attr:`PowerLawFit.law`.
        unit_hint: What to suggest when the half-widths are implausibly large (the command
            line says "did you mean --units mm?"); default: "did you mean mm?".

    Returns:
        A :class:`PowerLawFit` with c [m·N^-γ], γ, standard errors, 95 % intervals, R² and
        residuals in a [m].

    Raises:
        ValidationError: N ≤ 0, a ≤ 0, a non-finite value, mismatched lengths, fewer than 3
            points, or a single distinct N.
        UnknownNameError: an unknown ``method`` or ``shape``.
        SolverError: the nonlinear refinement failed to converge.
        ValidationError: a half-width above 1 m (certainly not in metres).

    Warns:
        PlausibilityWarning: half-widths above 0.1 m or all below 0.1 mm, γ ≤ 0, or an rms
            residual larger than the mean half-width (:mod:`grasp.plausibility`); the
            messages are also in :attr:`PowerLawFit.warning`.
    """
    if method not in METHODS:
        raise UnknownNameError("fit method", method, METHODS)
    if shape is not None:
        check_shape(shape)
    N_arr, a_arr = _validate(N, a)
    n = N_arr.size
    dof = n - 2
    t = _t_quantile(dof)

    weights = a_arr if method in ("weighted", "nonlinear") else np.ones_like(a_arr)
    ln_c, gamma, cov_log = _log_fit(N_arr, a_arr, weights)
    c = math.exp(ln_c)
    if method == "nonlinear":
        c, gamma, cov = _nonlinear_fit(N_arr, a_arr, c, gamma)
        c_se = math.sqrt(max(cov[0, 0], 0.0))
        c_ci = (c - t * c_se, c + t * c_se)
    else:
        ln_c_se = math.sqrt(max(cov_log[0, 0], 0.0))
        c_se = c * ln_c_se
        # Delta method: d c = c d(ln c), so the (c, γ) covariance scales the first row/col.
        jac = np.diag([c, 1.0])
        cov = jac @ cov_log @ jac
        c_ci = (math.exp(ln_c - t * ln_c_se), math.exp(ln_c + t * ln_c_se))
    gamma_se = math.sqrt(max(cov[1, 1], 0.0))

    residuals = a_arr - c * np.power(N_arr, gamma)
    ss_res = float(residuals @ residuals)
    dev = a_arr - a_arr.mean()
    ss_tot = float(dev @ dev)
    r_squared = 1.0 - ss_res / ss_tot if ss_tot > 0.0 else (1.0 if ss_res == 0.0 else 0.0)

    notes = plausibility.patch_data(float(a_arr.max()), unit_hint)
    notes += plausibility.fit_result(gamma, math.sqrt(ss_res / n), float(a_arr.mean()))
    for note in notes:
        plausibility.warn(note)
    outside = _range_warning(gamma, shape)
    if outside and gamma > 0.0:  # γ <= 0 is said by fit_result already
        notes.insert(0, outside)
    return PowerLawFit(
        c=c,
        gamma=gamma,
        c_stderr=c_se,
        gamma_stderr=gamma_se,
        c_ci=(float(c_ci[0]), float(c_ci[1])),
        gamma_ci=(gamma - t * gamma_se, gamma + t * gamma_se),
        r_squared=r_squared,
        residuals=residuals,
        method=method,
        n_points=n,
        shape=shape,
        warning="; ".join(notes) or None,
        covariance=cov,
        forces=N_arr,
        half_widths=a_arr,
    )
