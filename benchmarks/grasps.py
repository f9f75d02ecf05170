"""Seeded random 4-contact grasps of a 40 mm sphere (the speed benchmark's problem set).

- Sphere: **diameter 40 mm** (radius R = 20 mm), centred at the origin, as in
  ``tests/solvers/test_random_grasps.py``.
- Contacts: the thumb on one side, at a random azimuth ``φ`` on the equator (jitter
  ±0.25 rad in azimuth and elevation); the three fingers on the opposite hemisphere, at
  azimuths ``φ + π + (−0.7, 0, +0.7)`` and elevations ``(0.35, 0, −0.35)`` rad, each
  jittered by ±0.25 rad. Inward normals, frame y along world z projected on the tangent
  plane.
- Fingertips: hemispheres R = 7.6 mm of RTV 1701 (Table II), μ = 0.8, Hertz pressure.
  Exact model ``"power_law"``; the convex paths use ``"fixed_patch"`` frozen at
  ``PATCH_FORCE`` = 2 N (about the mean contact force of these grasps).
- Load: a 4.9 N force in a uniformly random direction plus a 0.03 N·m moment in an
  independent random direction (world, about the centre); objective min Σ f_z.
"""

from __future__ import annotations

import numpy as np

from grasp.contact.fingertips import Hemisphere
from grasp.grasping.problem import Contact, GraspProblem, contact_frame

RADIUS = 0.02  # m (40 mm diameter)
MU = 0.8
MATERIAL = "RTV 1701"
TIP_RADIUS = 0.0076  # m
PATCH_FORCE = 2.0  # N
FORCE = 4.9  # N
MOMENT = 0.03  # N*m
JITTER = 0.25  # rad
NAMES = ("thumb", "index", "middle", "ring")


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def grasp_geometry(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points (4, 3) [m], frames (4, 3, 3), wrench (6,) [N, N·m]) of grasp ``seed``."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0.0, 2.0 * np.pi)
    az = [phi, phi + np.pi - 0.7, phi + np.pi, phi + np.pi + 0.7]
    el = [0.0, 0.35, 0.0, -0.35]
    points, frames = [], []
    for a, e in zip(az, el, strict=True):
        a = a + rng.uniform(-JITTER, JITTER)
        e = e + rng.uniform(-JITTER, JITTER)
        p = RADIUS * np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        points.append(p)
        frames.append(contact_frame(-p / RADIUS, [0.0, 0.0, 1.0]))
    wrench = np.concatenate([FORCE * _unit(rng), MOMENT * _unit(rng)])
    return np.array(points), np.array(frames), wrench


def grasp_problem(seed: int, model: str = "power_law") -> GraspProblem:
    """Grasp ``seed`` with contact model ``model`` (``"power_law"`` or ``"fixed_patch"``)."""
    points, frames, wrench = grasp_geometry(seed)
    tip = Hemisphere(TIP_RADIUS, MATERIAL)
    contacts = [
        Contact(
            name,
            p,
            R,
            friction=MU,
            model=model,
            fingertip=tip,
            patch_force=PATCH_FORCE if model.startswith("fixed") else None,
        )
        for name, p, R in zip(NAMES, points, frames, strict=True)
    ]
    return GraspProblem(contacts, wrench=wrench, name=f"sphere40-{seed}")


def grasp_problem_hemicylinder(seed: int) -> GraspProblem:
    """Grasp ``seed`` with RTV 1701 hemicylinders (R = 7.6 mm, L = 15.2 mm), exact model."""
    from grasp.contact.fingertips import Hemicylinder

    points, frames, wrench = grasp_geometry(seed)
    tip = Hemicylinder(TIP_RADIUS, 2.0 * TIP_RADIUS, MATERIAL)
    contacts = [
        Contact(name, p, R, friction=MU, model="power_law", fingertip=tip)
        for name, p, R in zip(NAMES, points, frames, strict=True)
    ]
    return GraspProblem(contacts, wrench=wrench, name=f"sphere40-cyl-{seed}")
