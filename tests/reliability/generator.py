"""Seeded random grasps for the reliability suite (issue 16).

Each grasp has 2 to 5 contacts on a sphere or a box, each contact a point contact, a fixed
patch or a power-law patch (hemispherical fingertips of a random material and radius; from
seed :data:`HEMICYLINDERS_FROM` on, some power-law patches are hemicylinders of a random
radius and length, drawn from a second stream so that the grasps before it stay as they
were), a
random load (sometimes tiny, sometimes a pure force or a pure torque), and sometimes
normal-force bounds and a total normal-force budget. The same seed gives the same grasp.
"""

from __future__ import annotations

import numpy as np

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.grasping.grasp_map import contact_frame
from grasp.grasping.problem import Contact, GraspProblem

MATERIALS = ("RTV 23", "RTV 1701", "RTV 240")
MODELS = ("point", "fixed_patch", "power_law")

#: First seed whose power-law patches may be hemicylinders (about 40 % of them).
HEMICYLINDERS_FROM = 200


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _sphere_points(rng: np.random.Generator, k: int, radius: float) -> list[tuple]:
    out = []
    for _ in range(k):
        d = _unit(rng)
        out.append((radius * d, -d))
    return out


def _box_points(rng: np.random.Generator, k: int, half: np.ndarray) -> list[tuple]:
    out = []
    for _ in range(k):
        axis = int(rng.integers(3))
        sign = 1.0 if rng.random() < 0.5 else -1.0
        p = rng.uniform(-0.8, 0.8, size=3) * half
        p[axis] = sign * half[axis]
        n = np.zeros(3)
        n[axis] = -sign
        out.append((p, n))
    return out


def _load(rng: np.random.Generator, length: float) -> np.ndarray:
    """A random wrench [N, N·m]: magnitudes from 1e-3 to 30 N, some degenerate."""
    kind = rng.random()
    size = 10.0 ** rng.uniform(-3.0, 1.5)
    f = size * _unit(rng)
    m = size * length * rng.uniform(0.0, 1.0) * _unit(rng)
    if kind < 0.15:
        m[:] = 0.0  # a pure force
    elif kind < 0.25:
        f[:] = 0.0  # a pure torque
    elif kind < 0.3:
        f *= 1e-6  # a nearly pure torque
    return np.concatenate([f, m])


def random_grasp(seed: int) -> GraspProblem:
    """The random grasp of ``seed`` (module docstring)."""
    rng = np.random.default_rng(seed)
    cyl_rng = np.random.default_rng([seed, 1]) if seed >= HEMICYLINDERS_FROM else None
    k = int(rng.integers(2, 6))
    if rng.random() < 0.5:
        radius = rng.uniform(0.015, 0.08)
        sites = _sphere_points(rng, k, radius)
        length = radius
    else:
        half = rng.uniform(0.01, 0.06, size=3)
        sites = _box_points(rng, k, half)
        length = float(np.linalg.norm(half))
    mixed = rng.random() < 0.6
    base_model = MODELS[int(rng.integers(3))]
    bounded = rng.random() < 0.3
    contacts = []
    for i, (p, n) in enumerate(sites):
        model = MODELS[int(rng.integers(3))] if mixed else base_model
        tip = Hemisphere(
            float(rng.uniform(0.004, 0.02)), MATERIALS[int(rng.integers(len(MATERIALS)))]
        )
        mu = float(rng.uniform(0.3, 1.5))
        if model == "power_law" and cyl_rng is not None and cyl_rng.random() < 0.4:
            model = "hemicylinder"
            tip = Hemicylinder(
                float(cyl_rng.uniform(0.004, 0.02)),
                float(cyl_rng.uniform(0.008, 0.05)),
                MATERIALS[int(cyl_rng.integers(len(MATERIALS)))],
            )
        bounds = (0.0, None)
        if bounded:
            lo = float(rng.uniform(0.0, 0.5)) if rng.random() < 0.5 else 0.0
            bounds = (lo, lo + float(10.0 ** rng.uniform(0.0, 2.5)))
        contacts.append(
            Contact(
                f"c{i}",
                p,
                contact_frame(n),
                friction=mu,
                model=model,
                fingertip=None if model == "point" else tip,
                patch_force=float(10.0 ** rng.uniform(-1.0, 1.5))
                if model == "fixed_patch"
                else None,
                normal_force_bounds=bounds,
            )
        )
    budget = float(10.0 ** rng.uniform(0.0, 3.0)) if rng.random() < 0.25 else None
    objective = "min_max_normal_force" if rng.random() < 0.15 else "min_normal_force"
    return GraspProblem(
        contacts,
        wrench=_load(rng, length),
        objective=objective,
        normal_force_budget=budget,
        name=f"random-{seed}",
    )
