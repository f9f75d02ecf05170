"""The power law of soft-fingertip contact size, ``a = c N^γ``.

For a hemisphere, ``a`` is the radius of the circular patch and ``γ_sph = n/(2n+1)``
(Xydas & Kao; Eq. 1 of the seed). For a hemicylinder, ``a`` is the half-width of the
rectangular patch and ``γ_cy = n/(n+1)`` (Eq. 18). ``n`` in [0, 1] is the material's stress
exponent, so one material fitted on one shape predicts the other's exponent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp.errors import UnknownNameError, ValidationError

Shape = Literal["hemisphere", "hemicylinder"]
SHAPES: tuple[str, ...] = ("hemisphere", "hemicylinder")

#: Largest exponent of each shape: n = 1 (linear elasticity) gives Hertz (1/3) for a sphere
#: and Timoshenko-Goodier (1/2) for a cylinder (Eq. 1, Eq. 20).
GAMMA_MAX: dict[str, float] = {"hemisphere": 1.0 / 3.0, "hemicylinder": 0.5}


def check_shape(shape: str) -> str:
    """Return ``shape`` if it is a known fingertip shape, else raise UnknownNameError."""
    if shape not in SHAPES:
        raise UnknownNameError("fingertip shape", shape, SHAPES)
    return shape


def gamma_from_n(n: float, shape: str) -> float:
    """Power-law exponent of ``shape`` for stress exponent ``n`` (Eq. 1 and Eq. 18).

    Args:
        n: Stress exponent of the material, in [0, 1] (dimensionless).
        shape: ``"hemisphere"`` (γ = n/(2n+1)) or ``"hemicylinder"`` (γ = n/(n+1)).
    """
    check_shape(shape)
    n = check.in_range("n", n, 0.0, 1.0, "stress exponent")
    return n / (2.0 * n + 1.0) if shape == "hemisphere" else n / (n + 1.0)


def n_from_gamma(gamma: float, shape: str) -> float:
    """Stress exponent ``n`` from the exponent of ``shape`` (inverse of :func:`gamma_from_n`).

    Args:
        gamma: Exponent, in [0, 1/3] for a hemisphere or [0, 1/2] for a hemicylinder.
        shape: ``"hemisphere"`` (n = γ/(1-2γ)) or ``"hemicylinder"`` (n = γ/(1-γ)).
    """
    check_shape(shape)
    gamma = check.in_range("gamma", gamma, 0.0, GAMMA_MAX[shape], f"{shape} exponent")
    return gamma / (1.0 - 2.0 * gamma) if shape == "hemisphere" else gamma / (1.0 - gamma)


def predict_gamma(gamma: float, from_shape: str, to_shape: str) -> float:
    """Predict the exponent of ``to_shape`` from a measured exponent of ``from_shape``.

    One material has one stress exponent n, so e.g. RTV 23's γ_cy = 0.2427 gives
    n = 0.3205 and predicts γ_sph = 0.1953 (theory §2).
    """
    return gamma_from_n(n_from_gamma(gamma, from_shape), to_shape)


def critical_force(gamma1: float, gamma2: float) -> float:
    """Normal force at which two normalised patch growth rates are equal (Eq. 29) [N].

    ``N_C = exp(-(ln γ1 - ln γ2)/(γ1 - γ2))``; below it the finger with the smaller
    exponent grows its patch faster. For γ1 = 1/2, γ2 = 0.0495 it is 0.005896 N.
    """
    g1 = check.in_range("gamma1", gamma1, 0.0, 0.5, "power-law exponent")
    g2 = check.in_range("gamma2", gamma2, 0.0, 0.5, "power-law exponent")
    if g1 <= 0.0 or g2 <= 0.0:
        raise ValidationError("gamma", 0.0, "exponents > 0 (γ = 0 never grows)")
    if g1 == g2:
        raise ValidationError("gamma2", gamma2, f"an exponent different from gamma1 = {g1:g}")
    return math.exp(-(math.log(g1) - math.log(g2)) / (g1 - g2))


@dataclass(frozen=True)
class PowerLaw:
    """Contact-size law ``a = c N^γ`` (Eq. 18; Xydas & Kao for the hemisphere).

    Attributes:
        c: Coefficient in m·N^-γ (Table II gives it in mm·N^-γ: multiply by 1e-3).
        gamma: Exponent, in [0, 1/2]; in [0, 1/3] if ``shape`` is a hemisphere.
        shape: Optional fingertip shape the law was measured on; narrows the γ range.
    """

    c: float
    gamma: float
    shape: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "c", check.positive("c", self.c, "m·N^-γ"))
        high = 0.5
        if self.shape is not None:
            check_shape(self.shape)
            high = GAMMA_MAX[self.shape]
        what = f"{self.shape} exponent" if self.shape else "power-law exponent"
        object.__setattr__(self, "gamma", check.in_range("gamma", self.gamma, 0.0, high, what))

    @property
    def n(self) -> float:
        """Stress exponent implied by γ for this law's shape (needs ``shape``)."""
        if self.shape is None:
            raise ValidationError("shape", None, "a fingertip shape to convert γ to n")
        return n_from_gamma(self.gamma, self.shape)

    def half_width(self, N: ArrayLike) -> NDArray[np.float64] | float:
        """Patch half-width (hemicylinder) or radius (hemisphere) ``a = c N^γ`` [m].

        Args:
            N: Normal force(s) in N, >= 0; any shape.
        """
        arr = check.forces("N", N)
        out = self.c * np.power(arr, self.gamma)
        return float(out) if out.ndim == 0 else out

    def force_at(self, a: ArrayLike) -> NDArray[np.float64] | float:
        """Normal force that makes the patch half-width ``a`` (inverse law) [N].

        Args:
            a: Half-width(s) in m, >= 0. Needs γ > 0.
        """
        if self.gamma == 0.0:
            raise ValidationError("gamma", 0.0, "γ > 0 to invert the law")
        arr = check.forces("a", a)
        out = np.power(arr / self.c, 1.0 / self.gamma)
        return float(out) if out.ndim == 0 else out

    def normalized(self, N: ArrayLike) -> NDArray[np.float64] | float:
        """Normalised half-width ``a/c = N^γ`` (Eq. 27), in N^γ."""
        arr = check.forces("N", N)
        out = np.power(arr, self.gamma)
        return float(out) if out.ndim == 0 else out

    def growth_rate(self, N: ArrayLike) -> NDArray[np.float64] | float:
        """Growth rate of the normalised half-width ``d(a/c)/dN = γ N^(γ-1)`` (Eq. 28), in N^(γ-1).

        Infinite at N = 0 when 0 < γ < 1.
        """
        arr = check.forces("N", N)
        with np.errstate(divide="ignore"):
            out = self.gamma * np.power(arr, self.gamma - 1.0)
        return float(out) if out.ndim == 0 else out

    def derivative(self, N: ArrayLike) -> NDArray[np.float64] | float:
        """Growth of the half-width itself, ``da/dN = c γ N^(γ-1)`` [m/N]."""
        return self.c * self.growth_rate(N)
