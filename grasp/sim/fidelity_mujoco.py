"""``grasp fidelity --engine mujoco``: what MuJoCo can show of the soft-contact model.

MuJoCo's soft contact has no patch: with ``condim`` 4 (elliptic cone) a contact carries a
torsion ``|m| ≤ μ_t N`` with a constant length ``μ_t`` per contact pair. The check gives the
tip the library's law of Drake's linear field (``a = c N^¼``, ``c = (4R²/(πE))^¼``,
paraboloid pressure, docs/fidelity.md) so that both engines describe the same fingertip, sets
``μ_t`` to the library's ``m_max/N`` at the geometric mean of the forces, presses and spins
the tip on a plane at each force and reports the torsion against the library's. The radius
MuJoCo's torsion implies, ``m/((8/15) μ N)``, is fitted like a patch: its γ is 0.

The pinch is the library's pinch in :func:`grasp.sim.simulate` (the MuJoCo scene of
``grasp simulate``: torsion at the solved force, the load ramped on), at 1.0 and 0.9.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from grasp.contact.fitting import fit_power_law
from grasp.contact.power_law import PowerLaw
from grasp.errors import PlausibilityWarning
from grasp.sim.drake import DrakeOptions
from grasp.sim.fidelity import (
    DEFAULT_FORCES,
    PINCH_SCALES,
    FidelityReport,
    PinchLoad,
    _c,
    _forces,
    _pinch_record,
    geometric_mean,
    library_pinch,
    library_tip,
)

#: MuJoCo settings of the press: time step [s], spin [rad/s] and simulated time [s]. MuJoCo's
#: friction is soft: at 1 rad/s and 20 N the moment is velocity-limited to 0.37 of μ_t N;
#: from 3 rad/s it is μ_t N to 1e-10 at 0.5-20 N (measured).
TIMESTEP = 1e-3
SPIN_RATE = 10.0
PRESS_TIME = 0.3


def _press_xml(R: float, mu: float, mu_t: float) -> str:
    friction = f"{mu:.10g} {mu:.10g} {mu_t:.10g} 0 0"
    return (
        '<mujoco model="fidelity-press">'
        f'<option timestep="{TIMESTEP}" gravity="0 0 0" cone="elliptic" impratio="10" '
        'noslip_iterations="2" integrator="implicitfast"/>'
        "<worldbody>"
        '<geom name="plate" type="plane" size="0.1 0.1 0.01"/>'
        f'<body name="slider" pos="0 0 {R:.10g}">'
        '<joint name="slide" type="slide" axis="0 0 1" damping="5"/>'
        '<inertial pos="0 0 0" mass="0.05" diaginertia="1e-6 1e-6 1e-6"/>'
        '<body name="tip"><joint name="spin" type="hinge" axis="0 0 1"/>'
        '<inertial pos="0 0 0" mass="0.01" diaginertia="10 10 10"/>'
        f'<geom name="tip" type="sphere" size="{R:.10g}"/>'
        "</body></body></worldbody>"
        f'<contact><pair geom1="plate" geom2="tip" condim="4" friction="{friction}"/></contact>'
        '<actuator><motor name="push" joint="slide" gear="1"/></actuator>'
        "</mujoco>"
    )


def press_and_spin(force: float, R: float, mu: float, mu_t: float) -> tuple[float, float]:
    """Press a sphere of radius R [m] on a plane with ``force`` [N] while it spins.

    Returns the normal force and the torsion about the normal [N, N·m], means over the last
    50 steps, from ``mj_contactForce``.
    """
    from grasp.sim.simulate import require_mujoco

    mujoco = require_mujoco()
    model = mujoco.MjModel.from_xml_string(_press_xml(R, mu, mu_t))
    data = mujoco.MjData(model)
    data.ctrl[0] = -force
    data.qvel[1] = SPIN_RATE
    out = np.zeros(6)
    rows = []
    steps = int(round(PRESS_TIME / TIMESTEP))
    for k in range(steps):
        data.qvel[1] = SPIN_RATE  # a steady spin (the flywheel barely slows anyway)
        mujoco.mj_step(model, data)
        if k >= steps - 50 and data.ncon:
            mujoco.mj_contactForce(model, data, 0, out)
            rows.append((out[0], abs(out[3])))
    normal, torsion = np.mean(rows, axis=0)
    return float(normal), float(torsion)


def mujoco_fidelity(
    forces: Any = DEFAULT_FORCES,
    options: DrakeOptions | None = None,
    load: PinchLoad | None = None,
    threshold: bool = False,
) -> FidelityReport:
    """MuJoCo's constant torsion against the library's growing one, and the pinch.

    Args:
        forces: Normal forces of the press [N], at least 3 distinct values.
        options: Only the tip's ``radius``, ``modulus`` and ``friction`` are used.
        load: The pinched box and its load (:class:`~grasp.sim.fidelity.PinchLoad`).
        threshold: Unused (MuJoCo's cone is the library's ellipsoid: its threshold is 1).

    Raises:
        MissingDependencyError: MuJoCo is not installed (``pip install 'grasp[sim]'``).
    """
    from grasp.geometry.objects import Box
    from grasp.sim.simulate import require_mujoco, simulate

    require_mujoco()
    options = options or DrakeOptions()
    load = load or PinchLoad()
    forces = _forces(forces)
    R, mu = options.radius, options.friction
    tip = library_tip(PowerLaw(_c(R, options.modulus), 0.25, "hemisphere"), R)
    solution = library_pinch(tip, mu, load)  # the load checked before the presses
    reference = geometric_mean(forces)
    mu_t = float(tip.torsion_limit(reference, mu)) / reference
    measured = [press_and_spin(N, R, mu, mu_t) for N in forces]
    ck = tip.torsion_coefficient
    arms = [m / (ck * mu * n) for n, m in measured]  # the radius MuJoCo's torsion implies
    with warnings.catch_warnings():  # γ ≈ 0 is the finding here, not a data error
        warnings.simplefilter("ignore", PlausibilityWarning)
        fit = fit_power_law(forces, arms)
    torsion = []
    for N, (n, m) in zip(forces, measured, strict=True):
        lib = float(tip.torsion_limit(n, mu))  # at MuJoCo's own normal force
        torsion.append(
            {"force": N, "normal_force": n, "torsion": m, "library": lib, "ratio": m / lib}
        )
    box = Box((load.width,) * 3, mass=load.mass)
    runs = []
    for scale in PINCH_SCALES:
        result = simulate(box, solution, scale=scale)
        runs.append(
            {
                "scale": scale,
                "normal_force": scale * solution.to_dict()["contacts"][0]["normal_force"],
                "held": result.held,
                "translation_mm": result.translation_mm,
                "rotation_deg": result.rotation_deg,
            }
        )
    pinch = _pinch_record(solution, runs, load)
    pinch["exact_scale"] = None
    pinch["threshold"] = None
    return FidelityReport(
        engine="mujoco",
        gamma=fit.gamma,
        c=fit.c,
        gamma_theory=0.0,
        patch=[
            {"force": N, "radius": a, "theory": float(tip.half_width(N))}
            for N, a in zip(forces, arms, strict=True)
        ],
        torsion=torsion,
        pinch=pinch,
        settings={
            "radius": R,
            "modulus": options.modulus,
            "friction": mu,
            "torsion_length": mu_t,
            "torsion_reference_force": reference,
            "timestep": TIMESTEP,
            "spin_rate": SPIN_RATE,
            "condim": 4,
            "tip_law_c": tip.law.c,
            "tip_law_gamma": tip.law.gamma,
        },
        notes=[
            "MuJoCo has no patch: the torsion length is constant, so torsion grows as N while "
            "the library's grows as N^(1+gamma); the 'radius' rows are m/((8/15) mu N)",
            f"torsion length set to the library's at {reference:.3g} N (geometric mean of "
            "the forces): the ratio is 1 there, above 1 below it and below 1 above it",
            "the pinch runs in grasp simulate's scene, torsion set at the solved force: "
            "MuJoCo's elliptic cone is the library's ellipsoid, so it holds at 1.0",
        ],
    )
