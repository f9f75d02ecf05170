"""How well the library's soft-contact model matches an independent engine (``grasp fidelity``).

The check presses one fingertip on a rigid plate at several normal forces and lets two of
them pinch a box, in Drake (hydroelastic contact, SAP: :mod:`grasp.sim.drake`) or MuJoCo.
Nothing of the library is tuned to the engine: the engine's numbers go through the
library's own code and the report says where they agree (docs/fidelity.md).

Drake (:func:`drake_fidelity`):

- **patch**: the contact surface's area gives ``a = √(area/π)`` at each force; the
  library's fitter (:func:`grasp.contact.fit_power_law`, weighted) turns the rows into
  ``a = c N^γ``. Drake's linear pressure field predicts γ = 1/4 and
  ``c = (4R²/(πE))^¼`` while the depth is small against R (docs/fidelity.md).
- **torsion**: the friction moment at a slow steady spin against the library's
  ``torsion_limit`` of a hemisphere with that fitted law and the paraboloid pressure
  profile (``m_max = (8/15) μ a N``), one ratio per force.
- **pinch**: two tips hold a box of mass m under gravity and a twist T about the pinch axis;
  the library solves the minimum normal force N* of that grasp (power-law patch, the fitted
  law, paraboloid pressure); Drake squeezes with N* (``held_at_1``) and 0.9 N*
  (``held_at_0_9``).

MuJoCo (:func:`mujoco_fidelity`) has no patch: a contact's torsion is ``μ_t N`` with a
constant length μ_t (condim 4 here). The check sets μ_t to the library's torsion arm at the
geometric mean of the forces, spins the same tip and reports the torsion against the
library's, which grows as N^(1+γ) while MuJoCo's grows as N; the pinch is the same grasp
in :func:`grasp.sim.simulate` (the existing MuJoCo pinch scene, torsion at the solved force).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grasp import _validation as check
from grasp.contact import patch
from grasp.contact.fingertips import Hemisphere
from grasp.contact.fitting import fit_power_law
from grasp.contact.materials import Material
from grasp.contact.power_law import PowerLaw
from grasp.errors import UnknownNameError, ValidationError
from grasp.sim.drake import DrakeOptions, field_radius, field_torsion, pinch_hold, press_and_spin

#: Normal forces [N] of the press, 0.5 N to 20 N as in issue 21.
DEFAULT_FORCES: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
#: The torsion ratio is held to within :data:`TORSION_TOLERANCE` from this force up [N].
TORSION_CHECK_FORCE = 2.0
TORSION_TOLERANCE = 0.05
#: Squeeze factors of the pinch: the library's optimum and 10 % below it.
PINCH_SCALES = (1.0, 0.9)
#: Bisection steps of the Drake hold threshold (a bracket of 0.1 shrinks to 0.1/2^6 = 0.0016).
THRESHOLD_STEPS = 6
ENGINES = ("drake", "mujoco")
#: Version of the ``grasp fidelity --json`` record (``grasp schema fidelity``).
SCHEMA_VERSION = 1
#: Drake's fitted γ is checked against the linear field's 1/4 to within this (the deep
#: presses of 10-20 N bend a(N) below N^¼: measured 0.242).
GAMMA_TOLERANCE = 0.015
#: Drake's hold threshold is checked against the exact disk surface's ``exact_scale`` to
#: within this (relative; the bisection's own step is 0.0016).
THRESHOLD_TOLERANCE = 0.01


@dataclass(frozen=True)
class PinchLoad:
    """The pinched box and its load (SI).

    Attributes:
        mass: Box mass [kg]; its weight acts along -z, across the pinch axis x.
        twist: Moment about the pinch axis x [N·m].
        width: Box edge [m]; the tips touch the centres of its ±x faces.
    """

    mass: float = 0.1
    twist: float = 3.0e-4
    width: float = 0.04

    def __post_init__(self) -> None:
        check.positive("mass", self.mass, "kg")
        check.nonnegative("twist", self.twist, "N·m")
        check.positive("width", self.width, "m")


@dataclass
class FidelityReport:
    """What :func:`drake_fidelity` / :func:`mujoco_fidelity` measured (SI; see module doc).

    Attributes:
        engine: ``"drake"`` or ``"mujoco"``.
        gamma: Fitted exponent γ of ``a = c N^γ`` (MuJoCo: of the torsion arm's radius
            ``m/(c_k μ N)``, which does not grow).
        c: Fitted coefficient [m·N^-γ].
        gamma_theory: The engine's own prediction of γ (Drake 1/4, MuJoCo 0).
        patch: Rows ``{"force", "radius"}`` [N, m], plus the engine's theory ``"theory"``.
        torsion: Rows ``{"force", "torsion", "library", "ratio"}`` [N, N·m, N·m, -]; Drake
            adds ``"field"``, the linear field's own moment [N·m]
            (:func:`~grasp.sim.drake.field_torsion`).
        pinch: ``{"held_at_1", "held_at_0_9", "normal_force", "runs", ...}``.
        settings: The engine's settings.
        notes: What the engine can and cannot show.
    """

    engine: str
    gamma: float
    c: float
    gamma_theory: float
    patch: list[dict[str, float]]
    torsion: list[dict[str, float]]
    pinch: dict[str, Any]
    settings: dict[str, Any]
    notes: list[str] = field(default_factory=list)

    @property
    def checks(self) -> dict[str, bool]:
        """The engine's agreements with the library that the check asserts (module doc).

        Both engines: ``pinch_held_at_1`` (the library's optimum holds) and
        ``pinch_slips_at_0_9``. Drake also: ``gamma`` (within :data:`GAMMA_TOLERANCE` of
        1/4), ``torsion`` (every ratio within :data:`TORSION_TOLERANCE` from
        :data:`TORSION_CHECK_FORCE` up) and ``pinch_threshold`` (Drake's threshold within
        :data:`THRESHOLD_TOLERANCE` of ``exact_scale``, when it was bisected). With both a
        weight and a twist the library's ellipsoidal limit surface lies outside the exact
        one (``exact_scale`` > 1: its optimum is short, and the library says by how much);
        there the two pinch checks are those of the optimum solved inside the exact
        surface (``pinch["inner"]``: ``pinch_inner_held_at_1``,
        ``pinch_inner_slips_at_0_9``), and ``pinch_threshold`` checks the shortfall.
        """
        out: dict[str, bool] = {}
        if self.engine == "drake":
            out["gamma"] = abs(self.gamma - 0.25) <= GAMMA_TOLERANCE
            out["torsion"] = all(
                abs(r["ratio"] - 1.0) <= TORSION_TOLERANCE
                for r in self.torsion
                if r["force"] >= TORSION_CHECK_FORCE
            )
        exact, found = self.pinch.get("exact_scale"), self.pinch.get("threshold")
        inner = self.pinch.get("inner")
        if exact is not None and exact > 1.0 + THRESHOLD_TOLERANCE and inner is not None:
            # the ellipsoid's optimum is short of the exact surface by exact_scale, which
            # the library computes itself: the check is that Drake agrees with it, and
            # that the optimum solved inside the exact surface holds (and 0.9 of it slips)
            out["pinch_inner_held_at_1"] = bool(inner["held_at_1"])
            out["pinch_inner_slips_at_0_9"] = not inner["held_at_0_9"]
        else:
            out["pinch_held_at_1"] = bool(self.pinch["held_at_1"])
            out["pinch_slips_at_0_9"] = not self.pinch["held_at_0_9"]
        if exact is not None and found is not None:
            out["pinch_threshold"] = abs(found / exact - 1.0) <= THRESHOLD_TOLERANCE
        return out

    @property
    def torsion_ratio(self) -> list[float]:
        """Engine torsion / library torsion limit, one per force."""
        return [row["ratio"] for row in self.torsion]

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``grasp fidelity --json`` (its schema: ``grasp schema fidelity``)."""
        from grasp import __version__

        return {
            "grasp_version": __version__,
            "schema_version": SCHEMA_VERSION,
            "engine": self.engine,
            "gamma": self.gamma,
            "c": self.c,
            "gamma_theory": self.gamma_theory,
            "patch": self.patch,
            "torsion_ratio": self.torsion_ratio,
            "torsion": self.torsion,
            "pinch": self.pinch,
            "checks": self.checks,
            "agrees": all(self.checks.values()),
            "settings": self.settings,
            "notes": self.notes,
        }


def _forces(forces: Any) -> tuple[float, ...]:
    values = tuple(check.positive("force", f, "N") for f in forces)
    if len(set(values)) < 3:
        raise ValidationError("forces", list(forces), "at least 3 distinct normal forces [N]")
    return tuple(sorted(values))


def library_tip(law: PowerLaw, radius: float) -> Hemisphere:
    """The library's hemisphere of ``radius`` [m] with ``law`` and the paraboloid pressure."""
    material = Material(
        name="fidelity tip",
        hemisphere=PowerLaw(law.c, law.gamma, "hemisphere"),
        reference_radius=radius,
        source="grasp fidelity: fitted to the engine's patch",
    )
    return Hemisphere(radius, material, pressure="paraboloid")


def library_pinch(
    tip: Hemisphere, friction: float, load: PinchLoad, friction_safety_factor: float = 1.0
) -> Any:
    """The library's minimum-normal-force pinch of the load (power-law patches), solved.

    ``friction_safety_factor`` > 1 solves with ``μ/k`` (theory §9); ``1 /
    disk_inner_factor`` puts the ellipsoid inside the exact disk limit surface.
    """
    from grasp.grasping.problem import pinch
    from grasp.solvers import solve

    problem = pinch(
        load.width,
        friction=friction,
        model="power_law",
        fingertip=tip,
        mass=load.mass,
        wrench=[0.0, 0.0, 0.0, load.twist, 0.0, 0.0],
        name="fidelity pinch",
        friction_safety_factor=friction_safety_factor,
    )
    solution = solve(problem)
    if not solution.found:
        raise ValidationError("pinch load", load, f"a load the pinch can hold ({solution.status})")
    N = max(float(w[2]) for w in solution.wrenches_local[0])
    a = float(solution.problem.contacts[0].wrench_model.half_width(N) or 0.0)
    if a > tip.radius:
        # the power law is a small-patch law: past the tip's radius it no longer describes
        # the tip, and the pinch (at 10-100 times the pressed forces) checks nothing
        raise ValidationError(
            "twist" if load.twist > 0.0 else "mass",
            load.twist if load.twist > 0.0 else load.mass,
            "a load the pinch holds with a patch inside the fingertip",
            detail=f"the library's optimum needs N = {N:.3g} N per tip, where the patch "
            f"half-width {1e3 * a:.3g} mm exceeds the tip radius {1e3 * tip.radius:.3g} mm",
        )
    return solution


def _torsion_rows(forces: Any, torsions: Any, tip: Hemisphere, mu: float) -> list[dict]:
    rows = []
    for N, m in zip(forces, torsions, strict=True):
        lib = float(tip.torsion_limit(N, mu))
        rows.append({"force": N, "torsion": float(m), "library": lib, "ratio": float(m) / lib})
    return rows


def _pinch_record(solution: Any, runs: list[dict[str, Any]], load: PinchLoad) -> dict:
    contact = solution.to_dict()["contacts"][0]
    by_scale = {r["scale"]: r["held"] for r in runs}
    return {
        "held_at_1": by_scale[1.0],
        "held_at_0_9": by_scale[0.9],
        "normal_force": contact["normal_force"],
        "friction_utilisation": contact["friction_utilisation"],
        "torsion_utilisation": abs(contact["wrench_local"][5]) / contact["torsion_limit"],
        "mass": load.mass,
        "twist": load.twist,
        "width": load.width,
        "runs": runs,
    }


def drake_fidelity(
    forces: Any = DEFAULT_FORCES,
    options: DrakeOptions | None = None,
    load: PinchLoad | None = None,
    threshold: bool = True,
) -> FidelityReport:
    """Press, spin and pinch in Drake; fit and compare with the library (module doc).

    Args:
        forces: Normal forces of the press [N], at least 3 distinct values.
        options: The tip and Drake settings (:class:`~grasp.sim.drake.DrakeOptions`).
        load: The pinched box and its load (:class:`PinchLoad`).
        threshold: Also bisect the smallest squeeze factor that holds in Drake
            (:data:`THRESHOLD_STEPS` more pinches), to set beside ``exact_scale``.

    Raises:
        MissingDependencyError: pydrake is not installed (``pip install 'grasp[drake]'``).
    """
    options = options or DrakeOptions()
    load = load or PinchLoad()
    forces = _forces(forces)
    # the load checked with the linear field's law before minutes of Drake runs
    library_pinch(
        library_tip(
            PowerLaw(_c(options.radius, options.modulus), 0.25, "hemisphere"), options.radius
        ),
        options.friction,
        load,
    )
    samples = [press_and_spin(N, options) for N in forces]
    fit = fit_power_law(forces, [s.radius for s in samples], shape="hemisphere")
    tip = library_tip(fit.law, options.radius)
    mu = options.friction
    solution = library_pinch(tip, mu, load)
    contact = solution.to_dict()["contacts"][0]
    n_star = contact["normal_force"]

    def hold(scale: float) -> dict[str, Any]:
        return _hold_run(scale, n_star, load, options)

    runs = [hold(scale) for scale in PINCH_SCALES]
    pinch = _pinch_record(solution, runs, load)
    w = contact["wrench_local"]
    pinch["exact_scale"] = exact_hold_scale(tip, mu, math.hypot(w[0], w[1]), w[5], n_star)
    pinch["threshold"] = _threshold(hold, runs) if threshold else None
    # where the ellipsoid is short of the exact surface, the optimum solved inside it
    short = pinch["exact_scale"] > 1.0 + THRESHOLD_TOLERANCE
    pinch["inner"] = _inner_pinch(tip, mu, load, options) if short else None
    R, E = options.radius, options.modulus
    return FidelityReport(
        engine="drake",
        gamma=fit.gamma,
        c=fit.c,
        gamma_theory=0.25,
        patch=[
            {"force": s.force, "radius": s.radius, "theory": field_radius(s.force, R, E)}
            for s in samples
        ],
        torsion=[
            {**row, "field": field_torsion(row["force"], R, E, mu)}
            for row in _torsion_rows(forces, [s.torsion for s in samples], tip, mu)
        ],
        pinch=pinch,
        settings={**options.to_dict(), "fit_r_squared": fit.r_squared, "c_theory": _c(R, E)},
        notes=[
            "hydroelastic contact, SAP solver: the patch grows with the force, and its "
            "pressure is Drake's linear field (a paraboloid while the depth is small)",
            "gamma is fixed near 1/4 by the linear field: Drake cannot show another material's "
            "exponent; the fit falls below 1/4 as the depth grows (the 'theory' radius is the "
            "field's exact one at that force)",
            "the torsion ratio falls below 1 at the deepest presses: there the field's pressure "
            "is flatter than a paraboloid (its own moment is 0.978 of (8/15) mu a N at a depth "
            "of 0.39 R, the default 20 N)",
            "the library's limit surface is an ellipsoid; the exact disk surface lies inside "
            "it by up to 5.6 % (paraboloid) for mixed force and twist, so such a pinch is also "
            "solved with friction_safety_factor = 1/disk_inner_factor, inside the exact "
            "surface (docs/fidelity.md)",
        ],
    )


def _hold_run(scale: float, n_star: float, load: PinchLoad, options: Any) -> dict[str, Any]:
    """Drake's pinch squeezed with ``scale · n_star`` [N] per tip: a ``runs`` row."""
    run = pinch_hold(scale * n_star, load.mass, load.twist, width=load.width, options=options)
    return {
        "scale": scale,
        "normal_force": run.normal_force,
        "held": run.held,
        "translation_mm": run.translation_mm,
        "rotation_deg": run.rotation_deg,
    }


def _inner_pinch(tip: Hemisphere, mu: float, load: PinchLoad, options: Any) -> dict[str, Any]:
    """The pinch solved inside the exact disk surface, squeezed at 1 and 0.9 in Drake.

    ``friction_safety_factor = 1 / disk_inner_factor(paraboloid)`` scales the library's
    ellipsoid into the exact limit surface of the field's paraboloid pressure (theory §4),
    so its optimum is a guaranteed hold of the exact surface; 0.9 of it is below the exact
    surface's own threshold whenever ``exact_scale`` < 0.9 / 0.9436 · (inner N*/N*).
    """
    k = 1.0 / patch.disk_inner_factor(tip.pressure)
    solution = library_pinch(tip, mu, load, friction_safety_factor=k)
    n_inner = solution.to_dict()["contacts"][0]["normal_force"]
    runs = [_hold_run(scale, n_inner, load, options) for scale in PINCH_SCALES]
    by_scale = {r["scale"]: r["held"] for r in runs}
    return {
        "friction_safety_factor": k,
        "normal_force": n_inner,
        "held_at_1": by_scale[1.0],
        "held_at_0_9": by_scale[0.9],
        "runs": runs,
    }


def _threshold(hold: Any, runs: list[dict[str, Any]]) -> float | None:
    """Bisect the smallest holding squeeze factor in [0.9, 1.1]; the runs are kept in ``runs``.

    None when 1.1 does not hold either (or 0.9 already holds: the bracket is wrong).
    """
    done = {r["scale"]: r["held"] for r in runs}
    low, high = 0.9, 1.1
    if done.get(low, False):
        return None
    if 1.0 in done:
        low, high = (low, 1.0) if done[1.0] else (1.0, high)
    if high not in done:
        runs.append(hold(high))
        if not runs[-1]["held"]:
            return None
    for _ in range(THRESHOLD_STEPS):
        mid = 0.5 * (low + high)
        runs.append(hold(mid))
        low, high = (low, mid) if runs[-1]["held"] else (mid, high)
    return high


def _c(radius: float, modulus: float) -> float:
    """``c = (4R²/(πE))^¼`` [m·N^-¼] of the linear field on a plane at small depth."""
    return (4.0 * radius * radius / (math.pi * modulus)) ** 0.25


def run_fidelity(engine: str = "drake", **kwargs: Any) -> FidelityReport:
    """:func:`drake_fidelity` or :func:`mujoco_fidelity` by name."""
    if engine == "drake":
        return drake_fidelity(**kwargs)
    if engine == "mujoco":
        from grasp.sim.fidelity_mujoco import mujoco_fidelity

        return mujoco_fidelity(**kwargs)
    raise UnknownNameError("engine", engine, ENGINES)


def geometric_mean(values: Any) -> float:
    """Geometric mean of positive values (the MuJoCo torsion's reference force)."""
    return float(np.exp(np.mean(np.log(np.asarray(values, dtype=float)))))


def disk_limit_point(d: float) -> tuple[float, float]:
    """Exact limit surface of a sliding disk, paraboloid pressure (docs/theory.md, limit surface).

    The disk turns about the point ``(0, d)`` (in disk radii); returns ``(|f|/(μN),
    |m|/m_max)``, ``m_max = (8/15) μ N a``: :func:`grasp.contact.patch.disk_limit_point`
    with Drake's paraboloid profile.
    """
    return patch.disk_limit_point(d, patch.PARABOLOID)


def exact_hold_scale(tip: Hemisphere, mu: float, f_t: float, m_z: float, N: float) -> float:
    """Smallest factor s on ``N`` [N] at which the exact disk surface holds ``(f_t, m_z)``.

    The library's ellipsoid ``(f_t/(μN))² + (m_z/m_max)² ≤ 1`` is exact on the two axes and
    lies outside the exact surface elsewhere (by up to 5.6 % for the paraboloid), so at an
    ellipsoid-optimal N a mixed load needs s > 1 by that much; 1 for a pure force or twist.
    """
    from scipy.optimize import brentq

    def excess(s: float) -> float:
        n = s * N
        f = abs(f_t) / (mu * n)
        m = abs(m_z) / float(tip.torsion_limit(n, mu))
        if m == 0.0 or f == 0.0:
            return math.hypot(f, m) - 1.0
        angle = math.atan2(m, f)

        def off(d: float) -> float:
            F, M = disk_limit_point(d)
            return math.atan2(M, F) - angle

        d = brentq(off, 0.0, 1e3, xtol=1e-10)
        return math.hypot(f, m) - math.hypot(*disk_limit_point(d))

    return float(brentq(excess, 0.5, 2.0, xtol=1e-8))
