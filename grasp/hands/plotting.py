"""Matplotlib 3D view of a hand on an object: link skeleton, tips, object, contact normals."""

from __future__ import annotations

from typing import Any

import numpy as np

from grasp._validation import figure_path
from grasp.geometry import Box, Cylinder, GraspObject, MeshObject, Sphere
from grasp.hands.hand import Hand, as_pose
from grasp.hands.kinematics import contact_kinematics


def _object_surface(obj: GraspObject, n: int = 24) -> list[np.ndarray]:
    """Parametric surface patches (each (3, n, m) in world) of an object."""
    u = np.linspace(0, 2 * np.pi, n)
    if isinstance(obj, Sphere):
        v = np.linspace(0, np.pi, n // 2)
        U, V = np.meshgrid(u, v)
        local = obj.radius * np.stack([np.cos(U) * np.sin(V), np.sin(U) * np.sin(V), np.cos(V)])
        patches = [local]
    elif isinstance(obj, Cylinder):
        z = np.linspace(-0.5 * obj.height, 0.5 * obj.height, 2)
        U, Z = np.meshgrid(u, z)
        side = np.stack([obj.radius * np.cos(U), obj.radius * np.sin(U), Z])
        r = np.linspace(0, obj.radius, 2)
        U2, R2 = np.meshgrid(u, r)
        caps = [
            np.stack([R2 * np.cos(U2), R2 * np.sin(U2), np.full_like(U2, s * 0.5 * obj.height)])
            for s in (-1, 1)
        ]
        patches = [side, *caps]
    elif isinstance(obj, Box):
        h = obj.half_extents
        g = np.array([-1.0, 1.0])
        patches = []
        for k in range(3):
            i, j = [a for a in range(3) if a != k]
            A, B = np.meshgrid(g * h[i], g * h[j])
            for s in (-1, 1):
                face = np.zeros((3, 2, 2))
                face[i], face[j], face[k] = A, B, s * h[k]
                patches.append(face)
    else:  # pragma: no cover
        raise TypeError(f"cannot draw {type(obj).__name__}")
    out = []
    for P in patches:
        flat = P.reshape(3, -1).T
        out.append(obj.to_world(flat).T.reshape(P.shape))
    return out


def plot_grasp(
    hand: Hand,
    q: Any,
    obj: GraspObject,
    fingers: Any,
    base_pose: Any = None,
    ax: Any = None,
    normal_length: float = 0.03,
    title: str | None = None,
) -> Any:
    """Draw the hand's skeleton, its tips, the object and the contacts (inward normals).

    Returns the matplotlib 3D axes. Lengths in metres.
    """
    import matplotlib.pyplot as plt

    T = as_pose(base_pose)
    ck = contact_kinematics(hand, q, obj, fingers, T)
    if ax is None:
        fig = plt.figure(figsize=(6.5, 6))
        ax = fig.add_subplot(projection="3d")
    if isinstance(obj, MeshObject):
        V = obj.to_world(obj.vertices)
        ax.plot_trisurf(*V.T, triangles=obj.faces, color="tab:orange", alpha=0.35, linewidth=0)
    else:
        for P in _object_surface(obj):
            ax.plot_surface(
                *P, color="tab:orange", alpha=0.35, linewidth=0.3, edgecolor="tab:brown"
            )
    model, data = hand.model, hand.data
    hand.forward(ck.q)
    # Links: joint origins from parent to child, then to the tip centre.
    for j in range(1, model.njoints):
        parent = model.parents[j]
        a = T.act(data.oMi[parent].translation)
        b = T.act(data.oMi[j].translation)
        ax.plot(*np.column_stack([a, b]), color="0.25", lw=2.5)
        ax.scatter(*b, color="0.1", s=8)
    u = np.linspace(0, 2 * np.pi, 16)
    v = np.linspace(0, np.pi, 9)
    U, V = np.meshgrid(u, v)
    for f in hand.fingers:
        tip = hand.tip(f)
        M = hand.tip_pose_world(f, T)
        c = M.act(tip.offset)
        joint = T.act(data.oMi[model.frames[tip.frame_id].parentJoint].translation)
        ax.plot(*np.column_stack([joint, c]), color="0.25", lw=2.5)
        r = tip.radius
        S = np.stack([np.cos(U) * np.sin(V), np.sin(U) * np.sin(V), np.cos(V)]) * r
        ax.plot_wireframe(
            S[0] + c[0], S[1] + c[1], S[2] + c[2], color="tab:blue", lw=0.4, alpha=0.6
        )
    for c in ck.contacts:
        p, n = c.point_world, c.normal_world
        ax.scatter(*p, color="tab:red", s=25)
        ax.quiver(*(p - normal_length * n), *(normal_length * n), color="tab:red", lw=1.5)
        ax.text(*(p - 1.2 * normal_length * n), c.finger, fontsize=8)
    pts = np.vstack([T.act(data.oMi[j].translation) for j in range(model.njoints)])
    pts = np.vstack([pts, obj.origin_world + obj.bounding_radius * np.eye(3)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + 0.01
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    gaps = ", ".join(f"{c.finger} {c.gap * 1e3:+.3f}" for c in ck.contacts)
    ax.set_title(title or f"{hand.name}: gaps [mm] {gaps}", fontsize=9)
    return ax


def plot_inspection(report: Any, path: str | None = None, ax: Any = None) -> Any:
    """Draw an inspected URDF hand at its pre-shape: link skeleton, tips and pads.

    ``report`` is a ``grasp.hands.inspector.HandReport``; each finger's estimated tip
    is a circle of its radius at its centre, its pad direction an arrow, and the suggested
    hold point (where the object's centre goes) a cross. Saved to ``path`` if given.
    Returns the axes.

    Raises:
        ValidationError: ``path`` does not end in .png, .pdf or .svg.
    """
    import matplotlib.pyplot as plt

    from grasp.hands.hand import load_hand

    if path is not None:
        path = figure_path("--plot", path)

    h = load_hand(report.description(name=f"inspect:{report.urdf.stem}", torque_limit=1.0))
    h.forward(report.preshape)
    if ax is None:
        fig = plt.figure(figsize=(6, 6))
        ax = fig.add_subplot(projection="3d")
    from grasp.hands.collision import _links
    from grasp.hands.inspector import _shape_points

    model, data = h.model, h.data
    # the links' collision geometry (vertices of the convex hulls, primitives' corners)
    cloud = [
        np.array(
            [(data.oMi[s.joint_id] * s.placement).act(p) for p in _shape_points(s.geometry)[0]]
        )
        for s in _links(h.description)
    ]
    cloud = [c for c in cloud if len(c)]
    if cloud:
        pts = np.vstack(cloud)
        step = max(1, len(pts) // 4000)
        ax.scatter(*pts[::step].T, s=0.5, color="0.7", alpha=0.5, depthshade=False)
    # the joints' skeleton
    for j in range(1, model.njoints):
        a, b = data.oMi[int(model.parents[j])].translation, data.oMi[j].translation
        ax.plot(*np.stack([a, b]).T, color="0.4", lw=1.5)
    T = as_pose(None)
    ends = []
    for f in report.fingers:
        tip = h.tip(f.name)
        c = h.tip_centre_world(f.name, T)
        # the finger's last joint to its tip (the base for a fixed jaw)
        last = data.oMi[int(model.frames[tip.frame_id].parentJoint)].translation
        ax.plot(*np.stack([last, c]).T, color="0.4", lw=1.0, ls="--")
        pole = h.tip_pose_world(f.name, T).rotation @ tip.pole
        u = np.linspace(0, 2 * np.pi, 24)
        e1 = np.cross(pole, [1.0, 0.0, 0.0])
        if np.linalg.norm(e1) < 1e-6:
            e1 = np.cross(pole, [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(pole, e1)
        ring = c[:, None] + tip.radius * (np.outer(e1, np.cos(u)) + np.outer(e2, np.sin(u)))
        ax.plot(*ring, color="tab:orange", lw=1)
        ax.quiver(*c, *(0.02 * pole), color="tab:red", lw=1.2)
        ax.text(*c, f" {f.name}", fontsize=8)
        ends.append(c)
    ax.scatter(*np.array(report.hold_point), marker="x", color="tab:blue", s=40)
    pts = np.vstack([np.array(ends), [data.oMi[j].translation for j in range(model.njoints)]])
    mid, span = pts.mean(axis=0), max(float(np.ptp(pts, axis=0).max()), 0.05)
    for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, strict=True):
        setter(m - 0.6 * span, m + 0.6 * span)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(
        f"{report.urdf.name}: tips (orange), pads (red), hold point (x), links (grey)",
        fontsize=9,
    )
    if path is not None:
        ax.figure.savefig(path, dpi=120)
    return ax
