"""Two small hand-made grasps to look at, for the docs and the tests of :mod:`grasp.viz`.

They are **balanced, not optimised**: the contact wrenches are the least-squares correction
of chosen normal forces that makes the object's equilibrium exact (``G λ = −w_ext``), so the
pictures are physically consistent but are not solver output.

- :func:`box_pinch`: a 5 cm box held by two hemicylindrical RTV 23 fingertips (rectangular
  patches) and one hemispherical one (a disk) under gravity and a twist about z.
- :func:`allegro_sphere`: the Allegro right hand (example-robot-data) holding a sphere
  between thumb, index and middle fingertips (12 mm tips, RTV 23, disks).

``python -m grasp.viz.demo OUTDIR`` writes ``view_<name>.html`` and ``figure_<name>.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.geometry import Box, GraspObject, Sphere, contact_frame, grasp_map
from grasp.hands.registry import example_robot_data_share, hand, urdf_path
from grasp.viz.scene import MeshView, Scene, hand_meshes_from_urdf, scene_from_dict

#: Allegro right-hand configuration of :func:`allegro_sphere` (Pinocchio order: index,
#: thumb, middle, ring) [rad].
ALLEGRO_Q = (0.0, 0.6, 0.6, 0.4, 1.2, 0.4, 0.4, 0.4, 0.0, 0.6, 0.6, 0.4, 0.0, 0.6, 0.6, 0.4)
ALLEGRO_FINGERS = ("index", "middle", "thumb")
ALLEGRO_TIP_RADIUS = 0.012


def _balance(
    obj: GraspObject,
    points: np.ndarray,
    frames: np.ndarray,
    normal_force: float,
    wrench_ext: np.ndarray,
) -> np.ndarray:
    """Soft-finger wrenches (f, m_z) closest to pure squeezes that balance ``wrench_ext``."""
    k = len(points)
    G = grasp_map(points, frames, obj.origin_world)
    keep = np.array([j for i in range(k) for j in (6 * i, 6 * i + 1, 6 * i + 2, 6 * i + 5)])
    Gs = G[:, keep]
    lam0 = np.tile([0.0, 0.0, normal_force, 0.0], k)
    lam = lam0 - np.linalg.pinv(Gs) @ (Gs @ lam0 + wrench_ext)
    out = np.zeros((k, 6))
    out[:, [0, 1, 2, 5]] = lam.reshape(k, 4)
    return out


def _solution(
    obj: GraspObject,
    names: list[str],
    points: np.ndarray,
    frames: np.ndarray,
    tips: list[Any],
    wrench_ext: np.ndarray,
    normal_force: float,
    mu: float,
) -> dict[str, Any]:
    wrenches = _balance(obj, points, frames, normal_force, wrench_ext)
    contacts = []
    for name, p, R, w, tip in zip(names, points, frames, wrenches, tips, strict=True):
        N = float(w[2])
        contacts.append(
            {
                "name": name,
                "point": p.tolist(),
                "frame": R.tolist(),
                "model": "power_law",
                "friction": mu,
                "wrench_local": w.tolist(),
                "normal_force": N,
                "half_width": float(tip.half_width(N)),
                "half_length": getattr(tip, "half_length", None),
                "torsion_limit": float(tip.torsion_limit(N, mu)),
            }
        )
    return {
        "status": "demo (balanced, not optimised)",
        "object": {"origin": list(obj.position), "external_wrench": wrench_ext.tolist()},
        "contacts": contacts,
    }


def box_pinch() -> tuple[dict[str, Any], GraspObject]:
    """The ``--json``-style dictionary and object of the box demo (no hand)."""
    box = Box(size=(0.05, 0.05, 0.05), mass=0.15)
    cyl = Hemicylinder(0.0076, 0.0152, "RTV 23")
    sph = Hemisphere(0.0076, "RTV 23")
    points = np.array([[0.025, 0.0, 0.005], [-0.025, 0.0, 0.005], [0.0, 0.025, -0.01]])
    normals = [(-1.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, -1.0, 0.0)]
    frames = np.array([contact_frame(n, axis=(0.0, 0.0, 1.0)) for n in normals])
    load = np.array([0.0, 0.0, -9.81 * box.mass, 0.0, 0.0, 0.02])
    sol = _solution(box, ["left", "right", "back"], points, frames, [cyl, cyl, sph], load, 2.0, 0.6)
    return sol, box


def allegro_sphere() -> tuple[dict[str, Any], GraspObject, tuple[MeshView, ...]]:
    """The ``--json``-style dictionary, object and hand meshes of the Allegro demo."""
    import pinocchio as pin

    share = example_robot_data_share()
    urdf = urdf_path("allegro_right")
    tip_frames = hand("allegro_right").fingers
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    q = np.array(ALLEGRO_Q)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    names = list(ALLEGRO_FINGERS)
    tips_world = np.array([data.oMf[model.getFrameId(tip_frames[n])].translation for n in names])
    # The sphere through the three tip centres' circumcircle touches every tip.
    a, b, c = tips_world
    u, v = b - a, c - a
    w = np.cross(u, v)
    centre = a + (np.dot(v, v) * np.cross(w, u) + np.dot(u, u) * np.cross(v, w)) / (
        2.0 * np.dot(w, w)
    )
    dist = np.linalg.norm(tips_world - centre, axis=1)
    radius = float(dist.mean() - ALLEGRO_TIP_RADIUS)
    sphere = Sphere(radius=radius, mass=0.05, position=tuple(centre))
    out = (tips_world - centre) / dist[:, None]
    points = centre + radius * out
    frames = np.array([contact_frame(-u) for u in out])
    tip = Hemisphere(ALLEGRO_TIP_RADIUS, "RTV 23")
    load = np.array([0.0, 0.0, -9.81 * sphere.mass, 0.0, 0.0, 0.0])
    sol = _solution(sphere, names, points, frames, [tip] * 3, load, 1.5, 0.8)
    sol["hand"] = {"name": "allegro_right", "q": list(ALLEGRO_Q)}
    meshes = hand_meshes_from_urdf(urdf, q, None, package_dirs=[share])
    return sol, sphere, meshes


def demo_scenes() -> dict[str, Scene]:
    """Both demos as scenes: ``{"box_pinch": ..., "allegro_sphere": ...}``."""
    sol, box = box_pinch()
    sol2, sphere, meshes = allegro_sphere()
    return {
        "box_pinch": scene_from_dict(sol, box),
        "allegro_sphere": scene_from_dict(sol2, sphere, meshes),
    }


def main(argv: list[str] | None = None) -> int:
    """Write the demo pages and figures into the folder ``argv[0]``."""
    from grasp.viz.figure import draw
    from grasp.viz.html import write_html

    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args else ".")
    out.mkdir(parents=True, exist_ok=True)
    for name, scene in demo_scenes().items():
        print(write_html(scene, out / f"view_{name}.html"))
        print(draw(scene, out / f"figure_{name}.png"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
