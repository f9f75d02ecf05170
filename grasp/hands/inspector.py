"""What a URDF offers as a hand: fingers, tips, pads, limits, couplings, a ``[hand]`` table.

:func:`inspect_urdf` reads a URDF (optionally cut below a ``root`` frame,
:func:`grasp.hands.custom.subtree`) and finds, with no number given by hand:

- **fingers**: the chains of joints from the root to each leaf link (a link with no child
  link) on a joint with no child joint. A leaf on the base (a camera) is no finger, nor is
  a chain whose links lie inside the base's own geometry at rest (an actuator's dummy link).
  A gripper with a single moving jaw gets the base's fixed jaw as a finger with no joints
  (its tip frame is the base frame);
- **tips**: from the collision geometry carried by the finger's last joint (meshes through
  Pinocchio's geometry model, whose vertices coal holds): the finger's direction ``d`` runs
  from the joint to the geometry's centroid; the pad side ``n`` is the way the tip moves
  when the joint closes (towards the other tips), at right angles to ``d``. A sphere of the
  link's half-thickness along ``n`` (in its last 15 mm), touching its far end, is the tip:
  its centre is ``tip_offset``, its pole (the middle of the pad half) ``n + d``, normalised.
  A collision sphere at the far end is taken as it is (the Allegro's 12 mm tips);
- joint **limits** and efforts, **mimic** couplings (URDF ``<mimic>``), a **pre-shape** (the
  middle of each range, couplings applied);
- **self-collision pairs** that overlap at the pre-shape: a model's own links often do at
  rest (the Hey5 palm and its knuckles); they are excluded, as an SRDF ``disable_collisions``
  would, and listed;
- a **hold point**, where the object's centre goes in the base frame: the mean of the tip
  centres at the pre-shape (the suggested base pose puts the object's centre there).

:meth:`HandReport.description` is the registry record; :meth:`HandReport.hand_toml` a
``[hand]`` table for a problem file.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from grasp.errors import ValidationError
from grasp.hands.registry import HandDescription, TipDefault

#: Length of the distal stretch of a link whose thickness sets the tip radius [m].
TIP_WINDOW = 0.015
#: Estimated tip radii are kept within these bounds [m].
TIP_RADIUS_BOUNDS = (0.003, 0.03)
#: A finger's geometry spans at least this much [m]; smaller ones are dummy links.
MIN_FINGER_SIZE = 0.005
#: The pre-shape is the first of ``s · middle of the ranges + (1 − s) · 0`` (0 clipped to
#: the limits: straight fingers in most URDFs) at which no mounted tip overlaps anything.
PRESHAPE_STEPS = (1.0, 0.6, 0.3, 0.0)
#: The suggested object radius is rounded up to a multiple of this [m].
OBJECT_RADIUS_STEP = 0.005
#: Words that name fingers, looked for in the tip links' names.
FINGER_WORDS = ("thumb", "index", "middle", "ring", "little", "pinky", "mrl")


@dataclass(frozen=True)
class FingerReport:
    """One finger found in the URDF.

    Attributes:
        name: Finger name (a word of the tip link's name, e.g. ``"index"``).
        tip_frame: The leaf link its tip is expressed in.
        joints: The joints that move it, root first (empty for a fixed jaw).
        tip_offset: Estimated tip centre in the tip frame [m].
        tip_pole: Estimated pad direction (pole of the hemisphere) in the tip frame.
        tip_radius: Estimated radius of the link's tip [m].
        geometry: What the estimate was made from (``"sphere"``, ``"mesh"``, ...).
    """

    name: str
    tip_frame: str
    joints: tuple[str, ...]
    tip_offset: tuple[float, float, float]
    tip_pole: tuple[float, float, float]
    tip_radius: float
    geometry: str


@dataclass(frozen=True)
class HandReport:
    """What :func:`inspect_urdf` found (see the module docstring).

    Attributes:
        urdf: The file.
        root: The frame the hand was cut below, or None (the URDF's root link).
        base_frame: The hand's base frame.
        fingers: The fingers found.
        joints: Joint names, Pinocchio order; ``lower``, ``upper`` [rad or m], ``effort``
            [N·m or N] their URDF limits.
        mimic: ``(joint, mimicked, multiplier, offset)`` couplings.
        preshape: The pre-shape [rad or m], Pinocchio order.
        excluded_pairs: ``(link_a, link_b, signed distance [m])`` overlapping at the
            pre-shape (excluded from the self-collision check).
        hold_point: Where the object's centre goes in the base frame [m].
        object_radius: Radius of a sphere at the hold point that the pre-shape's tips
            surround [m]: their mean distance from it less their radius, rounded up to
            :data:`OBJECT_RADIUS_STEP` (a first object to try).
        opposing: The finger that opposes the others (one named thumb; of two the second;
            else the one whose pad faces the others' pads most), or None.
        notes: What was left out, and why.
        package_dirs: Folders the meshes were resolved in.
    """

    urdf: Path
    root: str | None
    base_frame: str
    fingers: tuple[FingerReport, ...]
    joints: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    effort: tuple[float, ...]
    mimic: tuple[tuple[str, str, float, float], ...]
    preshape: tuple[float, ...]
    excluded_pairs: tuple[tuple[str, str, float], ...]
    hold_point: tuple[float, float, float]
    opposing: str | None
    notes: tuple[str, ...] = ()
    package_dirs: tuple[str, ...] = field(default_factory=tuple)
    object_radius: float | None = None

    def description(
        self, name: str | None = None, torque_limit: Any = None, **kw: Any
    ) -> HandDescription:
        """The registry record of the hand (``register_hand`` it to use it by name)."""
        from grasp.hands.custom import describe_urdf

        tips = {f.name: f.tip_frame for f in self.fingers}
        finger_tips = {
            f.name: TipDefault(
                "hemisphere", f.tip_radius, None, f.tip_offset, (0, 1, 0), f.tip_pole
            )
            for f in self.fingers
        }
        args: dict[str, Any] = dict(
            name=name,
            torque_limit=torque_limit,
            package_dirs=self.package_dirs,
            root=self.root,
            preshape=self.preshape,
            hold_point=self.hold_point,
            opposing=self.opposing,
            finger_tips=finger_tips,
            mimic=self.mimic,
            excluded_pairs=[(a, b) for a, b, _ in self.excluded_pairs],
        )
        args.update(kw)
        return describe_urdf(self.urdf, tips, **args)

    def to_dict(self, relative_to: Path | None = None) -> dict[str, Any]:
        """A JSON-ready record (lengths in m), with ``hand_toml``."""
        return {
            "urdf": str(self.urdf),
            "root": self.root,
            "base_frame": self.base_frame,
            "fingers": [
                {
                    "name": f.name,
                    "tip_frame": f.tip_frame,
                    "joints": list(f.joints),
                    "tip_offset_m": list(f.tip_offset),
                    "tip_pole": list(f.tip_pole),
                    "tip_radius_m": f.tip_radius,
                    "estimated_from": f.geometry,
                }
                for f in self.fingers
            ],
            "joints": [
                {"name": j, "lower": lo, "upper": hi, "effort": e}
                for j, lo, hi, e in zip(
                    self.joints, self.lower, self.upper, self.effort, strict=True
                )
            ],
            "mimic": [
                {"joint": j, "mimics": s, "multiplier": m, "offset": o} for j, s, m, o in self.mimic
            ],
            "preshape": list(self.preshape),
            "excluded_collision_pairs": [
                {"links": [a, b], "distance_m": d} for a, b, d in self.excluded_pairs
            ],
            "hold_point_m": list(self.hold_point),
            "object_radius_m": self.object_radius,
            "opposing": self.opposing,
            "notes": list(self.notes),
            "hand_toml": self.hand_toml(relative_to),
        }

    def hand_toml(self, relative_to: Path | None = None) -> str:
        """A ``[hand]`` table for a problem file in folder ``relative_to`` (default: cwd)."""
        import os

        here = Path.cwd() if relative_to is None else Path(relative_to)
        try:
            urdf = os.path.relpath(self.urdf, here)
        except ValueError:  # another drive
            urdf = str(self.urdf)

        def vec(v: Sequence[float]) -> str:  # rounding noise (|x| < 1e-12, m or rad) is 0
            return "[" + ", ".join(f"{x:.6g}" if abs(x) >= 1e-12 else "0" for x in v) + "]"

        def table(items: dict[str, str]) -> str:
            return "{ " + ", ".join(f"{_key(k)} = {v}" for k, v in items.items()) + " }"

        lines = ["[hand]", f"urdf = {_string(urdf)}"]
        if self.root is not None:
            lines.append(f"root = {_string(self.root)}")
        dirs = [os.path.relpath(d, here) for d in self.package_dirs]
        if dirs:
            lines.append("package_dirs = [" + ", ".join(_string(d) for d in dirs) + "]")
        lines.append("tips = " + table({f.name: _string(f.tip_frame) for f in self.fingers}))
        lines.append("fingers = [" + ", ".join(_string(f.name) for f in self.fingers) + "]")
        lines.append("tip_offset = " + table({f.name: vec(f.tip_offset) for f in self.fingers}))
        lines.append("tip_pole = " + table({f.name: vec(f.tip_pole) for f in self.fingers}))
        lines.append(f"preshape = {vec(self.preshape)}")
        lines.append(f"hold_point = {vec(self.hold_point)}")
        if self.opposing is not None:
            lines.append(f"opposing = {_string(self.opposing)}")
        if self.excluded_pairs:
            pairs = ", ".join(f"[{_string(a)}, {_string(b)}]" for a, b, _ in self.excluded_pairs)
            lines.append(f"exclude_collisions = [{pairs}]")
        radii = sorted({round(f.tip_radius * 1e3, 1) for f in self.fingers})
        lines.append(
            f"# tip radii measured on the links: {', '.join(f'{r:g}' for r in radii)} mm "
            "([fingertip] radius is the soft tip mounted there)"
        )
        return "\n".join(lines) + "\n"


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _key(s: str) -> str:
    return s if s.replace("_", "").replace("-", "").isalnum() else _string(s)


# ---------------------------------------------------------------------------- geometry
_DIRS = np.array([v for v in np.ndindex(3, 3, 3) if v != (1, 1, 1)], dtype=float)  # 26 directions
_DIRS = (_DIRS - 1.0) / np.linalg.norm(_DIRS - 1.0, axis=1)[:, None]


def _shape_points(geometry: Any) -> tuple[np.ndarray, str]:
    """Points of a coal shape in its own frame (vertices, or samples of a primitive)."""
    if isinstance(geometry, coal.Sphere):
        return geometry.radius * _DIRS, "sphere"
    if isinstance(geometry, coal.Box):
        h = np.asarray(geometry.halfSide, dtype=float)
        return np.array(list(np.ndindex(2, 2, 2)), dtype=float) * 2 * h - h, "box"
    if isinstance(geometry, coal.Cylinder | coal.Capsule):
        r, h = float(geometry.radius), float(geometry.halfLength)
        a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        ring = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=1)
        pts = [ring + [0, 0, h], ring - [0, 0, h]]
        if isinstance(geometry, coal.Capsule):
            pts.append(np.array([[0, 0, h + r], [0, 0, -h - r]]))
        return np.vstack(pts), type(geometry).__name__.lower()
    if isinstance(geometry, coal.BVHModelBase):
        return np.asarray(geometry.vertices(), dtype=float), "mesh"
    if isinstance(geometry, coal.ConvexBase):
        return np.asarray(geometry.points(), dtype=float), "mesh"
    return np.zeros((0, 3)), type(geometry).__name__


def _joint_points(collision: Any, joint: int) -> tuple[np.ndarray, list[tuple[Any, Any]], str]:
    """Points (joint frame) of the geometry on ``joint``, the spheres, what they came from."""
    pts, spheres, kinds = [], [], []
    for g in collision.geometryObjects:
        if int(g.parentJoint) != joint:
            continue
        p, kind = _shape_points(g.geometry)
        if len(p):
            pts.append(np.array([g.placement.act(x) for x in p]))
            kinds.append(kind)
        if isinstance(g.geometry, coal.Sphere):
            spheres.append((np.array(g.placement.translation), float(g.geometry.radius)))
    points = np.vstack(pts) if pts else np.zeros((0, 3))
    return points, spheres, "+".join(sorted(set(kinds))) or "none"


def _estimate_tip(
    points: np.ndarray, spheres: list, origin: np.ndarray, d: np.ndarray, n: np.ndarray
) -> tuple[np.ndarray, float, str | None]:
    """Tip centre and radius from geometry points (all in one frame), finger direction d.

    The sphere of the link's half-thickness along ``n`` over its last :data:`TIP_WINDOW`,
    centred across it and touching the far end; a collision sphere reaching the far end
    is used as it is.
    """
    proj = (points - origin) @ d
    far = float(proj.max())
    for c, r in spheres:
        if float((c - origin) @ d) + r >= far - 1e-6:
            return c, r, "sphere"
    window = points[proj >= far - TIP_WINDOW]
    b = np.cross(d, n)
    along_n = window @ n
    along_b = window @ b
    radius = 0.5 * float(along_n.max() - along_n.min())
    radius = float(np.clip(radius, *TIP_RADIUS_BOUNDS))
    centre = (
        origin
        + (far - radius) * d
        + 0.5 * float(along_n.max() + along_n.min()) * n
        + 0.5 * float(along_b.max() + along_b.min()) * b
        - (origin @ n) * n
        - (origin @ b) * b
    )
    return centre, radius, None


def _unit(v: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1e-12 else v


def _pole(model: pin.Model, joint: int, n: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The pad's pole: for a curling finger, between the pad side and the finger's end.

    A finger of several joints whose last is revolute touches with its pad and its end; a
    jaw (one joint, or a prismatic last joint) with its inner face: the pad side itself.
    """
    chain = list(model.supports[joint])[1:]
    kind = model.joints[joint].shortname().removeprefix("JointModel")
    prismatic = kind.startswith("P")
    if len(chain) <= 1 or prismatic:
        return n
    return _unit(n + d)


def _finger_name(tip: str, taken: set[str]) -> str:
    low = tip.lower()
    for word in FINGER_WORDS:
        if word in low and word not in taken:
            return word
    name = "".join(c if c.isalnum() else "_" for c in low).strip("_")
    for cut in ("_link", "link", "_tip"):
        name = name.removesuffix(cut) if name != cut else name
    base, k = name or "finger", 1
    while name in taken or not name:
        k += 1
        name = f"{base}_{k}"
    return name


def _leaf_joints(model: pin.Model) -> dict[int, list[int]]:
    """Joint → its leaf links (BODY frames with no child frame), for joints with no child."""
    has_child = {int(f.parentFrame) for i, f in enumerate(model.frames) if int(f.parentFrame) != i}
    parents = {int(model.parents[j]) for j in range(1, model.njoints)}
    out: dict[int, list[int]] = {}
    for i, f in enumerate(model.frames):
        if f.type != pin.FrameType.BODY or i in has_child:
            continue
        j = int(f.parentJoint)
        if j != 0 and j not in parents:
            out.setdefault(j, []).append(i)
    return out


def _load(urdf: Path, root: str | None, dirs: tuple[str, ...]):
    from grasp.hands.custom import subtree
    from grasp.hands.registry import read_urdf

    model, collision, visual = read_urdf(urdf, dirs)
    base = model.frames[1].name if len(model.frames) > 1 else "universe"
    if root is not None:
        model, collision, visual = subtree(model, collision, visual, root, str(urdf))
        base = root
    if any(model.nqs[j] != 1 or model.nvs[j] != 1 for j in range(1, model.njoints)):
        raise ValidationError(
            "hand.urdf", str(urdf), "a hand of revolute and prismatic joints (nq = nv = 1 each)"
        )
    if model.njoints < 2:
        raise ValidationError(
            "hand.root" if root else "hand.urdf",
            root or str(urdf),
            "a hand with moving joints",
            detail="no joint below it",
        )
    return model, collision, base


def _preshape(model: pin.Model, mimic: Sequence[tuple[str, str, float, float]]) -> np.ndarray:
    lo, hi = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    q = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
    names = list(model.names[1:])
    for joint, source, mult, off in mimic:
        i = names.index(joint)
        q[i] = np.clip(mult * q[names.index(source)] + off, lo[i], hi[i])
    return q


def _inside_base(points_base: np.ndarray, base_points: np.ndarray) -> bool:
    """Whether all the points lie inside the convex hull of the base's geometry."""
    if len(base_points) < 4 or not len(points_base):
        return False
    from scipy.spatial import ConvexHull, Delaunay

    try:
        hull = base_points[ConvexHull(base_points).vertices]
        return bool(np.all(Delaunay(hull).find_simplex(points_base) >= 0))
    except Exception:  # noqa: BLE001 - flat or degenerate hulls: not inside
        return False


def inspect_urdf(
    urdf: str | Path, root: str | None = None, package_dirs: Sequence[str | Path] = ()
) -> HandReport:
    """Find the fingers, tips, limits, couplings and overlapping links of a URDF hand.

    Args:
        urdf: The URDF file.
        root: Frame whose subtree is the hand (a hand at the end of an arm), or None.
        package_dirs: Folders to resolve ``package://`` URIs in (example-robot-data's are
            always searched).

    Raises:
        ValidationError: unreadable file, an unknown or ambiguous ``root``, joints other
            than revolute and prismatic, or no finger found.
    """
    from grasp.hands.custom import urdf_mimic

    path = Path(urdf).expanduser().resolve()
    if not path.is_file():
        raise ValidationError("hand.urdf", str(urdf), "an existing URDF file")
    dirs = tuple(str(Path(d).expanduser().resolve()) for d in package_dirs)
    model, collision, base = _load(path, root, dirs)
    names = tuple(model.names[1:])
    notes: list[str] = []
    mimic = []
    for m in urdf_mimic(path):
        if m[0] in names and m[1] in names and m[1] not in {x[0] for x in urdf_mimic(path)}:
            mimic.append(m)
        elif m[0] in names:
            notes.append(f"mimic of {m[0]} ignored: it names {m[1]!r}, not an independent joint")
    q = _preshape(model, mimic)
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    base_points, _, _ = _joint_points(collision, 0)
    leaves = _leaf_joints(model)
    found = []  # (joint, tip frame id, points, spheres, kind)
    for j, frames in sorted(leaves.items()):
        pts, spheres, kind = _joint_points(collision, j)
        tip_name = model.frames[frames[0]].name
        if not len(pts):
            notes.append(f"{tip_name} is no finger: its joint {model.names[j]} carries no geometry")
            continue
        if _inside_base(np.array([data.oMi[j].act(p) for p in pts]), base_points):
            notes.append(
                f"{tip_name} is no finger: its geometry lies inside the base's at rest "
                f"(an actuator's or a dummy link; joint {model.names[j]})"
            )
            continue
        if float(np.max(np.ptp(pts, axis=0))) < MIN_FINGER_SIZE:
            notes.append(
                f"{tip_name} is no finger: its geometry is smaller than "
                f"{MIN_FINGER_SIZE * 1e3:g} mm (a dummy link; joint {model.names[j]})"
            )
            continue
        tips = [f for f in frames if "tip" in model.frames[f].name.lower()] or frames
        found.append((j, tips[0], pts, spheres, kind))
    if not found:
        leaf_names = ", ".join(model.frames[f].name for v in leaves.values() for f in v)
        raise ValidationError(
            "hand.root" if root else "hand.urdf",
            root or str(path),
            "a hand with fingers (chains of joints ending in a link with geometry)",
            detail=f"leaf links found: {leaf_names or 'none'}",
        )
    # first pass: the far points of the fingers, for the grasp centre
    fars = []
    for j, _, pts, _, _ in found:
        c = pts.mean(axis=0)
        d = _unit(c) if np.linalg.norm(c) > 1e-3 else np.array([0.0, 0.0, 1.0])
        fars.append(data.oMi[j].act(pts[int(np.argmax(pts @ d))]))
    centre = np.mean(fars, axis=0)
    fingers: list[FingerReport] = []
    taken: set[str] = set()
    for (j, fid, pts, spheres, kind), far in zip(found, fars, strict=True):
        M = data.oMi[j]
        c = pts.mean(axis=0)
        if np.linalg.norm(c) > 1e-3:
            d = _unit(c)
        else:  # geometry around the joint: the finger runs from the parent joint to it
            d = _unit(M.actInv(data.oMi[int(model.parents[j])].translation) * -1.0)
        J = np.array(pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED))
        col = J.reshape(6, model.nv)[:, model.idx_vs[j]]
        v = col[:3] + np.cross(col[3:], far - M.translation)  # the far point's motion
        towards = centre - far
        if len(found) == 1 or abs(v @ towards) < 1e-9 * max(np.linalg.norm(towards), 1e-9):
            sign = (
                1.0
                if (model.upperPositionLimit[model.idx_qs[j]] - q[model.idx_qs[j]]) >= 0
                else -1.0
            )
        else:
            sign = 1.0 if v @ towards > 0 else -1.0
        n = M.rotation.T @ (sign * v)
        n = _unit(n - (n @ d) * d)
        o = np.zeros(3)
        centre_j, radius, how = _estimate_tip(pts, spheres, o, d, n)
        F = model.frames[fid].placement
        name = _finger_name(model.frames[fid].name, taken)
        taken.add(name)
        fingers.append(
            FingerReport(
                name=name,
                tip_frame=model.frames[fid].name,
                joints=tuple(model.names[k] for k in list(model.supports[j])[1:]),
                tip_offset=tuple(float(x) for x in F.actInv(centre_j)),
                tip_pole=tuple(float(x) for x in F.rotation.T @ _pole(model, j, n, d)),
                tip_radius=radius,
                geometry=how or kind,
            )
        )
    if len(fingers) == 1 and len(base_points):
        fingers.append(_fixed_jaw(model, data, found[0], fingers[0], base_points, base, taken))
        notes.append(
            f"one moving finger only: the base's fixed jaw is finger {fingers[-1].name!r} "
            "(no joints: the base pose places it)"
        )
    hint = _shared_chain_hint(model, fingers)
    if hint:
        notes.append(hint)
    opposing = next((f.name for f in fingers if f.name == "thumb"), None)
    if opposing is None and len(fingers) == 2:
        opposing = fingers[1].name
    report = HandReport(
        urdf=path,
        root=root,
        base_frame=base,
        fingers=tuple(fingers),
        joints=names,
        lower=tuple(float(x) for x in model.lowerPositionLimit),
        upper=tuple(float(x) for x in model.upperPositionLimit),
        effort=tuple(float(x) for x in model.effortLimit),
        mimic=tuple(mimic),
        preshape=tuple(float(x) for x in q),
        excluded_pairs=(),
        hold_point=(0.0, 0.0, 0.0),
        opposing=opposing,
        notes=tuple(notes),
        package_dirs=dirs,
    )
    return _with_overlaps_and_hold(report)


def _shared_chain_hint(model: pin.Model, fingers: Sequence[FingerReport]) -> str:
    """A note when every finger hangs from the same joints (an arm carrying the hand)."""
    moving = [f.joints for f in fingers if f.joints]
    if len(moving) < 2:
        return ""
    shared = 0
    while all(len(j) > shared + 1 and j[shared] == moving[0][shared] for j in moving):
        shared += 1
    if not shared:
        return ""
    last = model.getJointId(moving[0][shared - 1])
    link = next(
        (f.name for f in model.frames if f.parentJoint == last and f.type == pin.FrameType.BODY),
        model.names[last],
    )
    return (
        f"every finger hangs from the same {shared} joint(s) ({moving[0][0]} .. "
        f"{moving[0][shared - 1]}): an arm carrying the hand? Inspect the hand alone with "
        f"--root {link} (or a frame below it)"
    )


def _fixed_jaw(model, data, moving, finger: FingerReport, base_points, base: str, taken):
    """The base's fixed jaw opposite a single moving jaw (tip frame: the base frame)."""
    _, fid, _, _, _ = moving
    d = _unit(base_points.mean(axis=0))  # the base's own length, from its origin
    moving_tip = (data.oMf[fid]).act(np.array(finger.tip_offset))
    proj = base_points @ d
    far_pt = base_points[int(np.argmax(proj))]
    n = moving_tip - far_pt
    n = _unit(n - (n @ d) * d)
    centre, radius, _ = _estimate_tip(base_points, [], np.zeros(3), d, n)
    name = "fixed" if "fixed" not in taken else "fixed_jaw"
    return FingerReport(
        name=name,
        tip_frame=base,
        joints=(),
        tip_offset=tuple(float(x) for x in centre),
        tip_pole=tuple(float(x) for x in n),
        tip_radius=radius,
        geometry="mesh of the base",
    )


def _with_overlaps_and_hold(report: HandReport) -> HandReport:
    """Add the pairs overlapping at the pre-shape and the hold point (tips' mean)."""
    from dataclasses import replace

    from grasp.hands.collision import SelfCollisionChecker
    from grasp.hands.hand import load_hand

    desc = report.description(name=f"inspect:{report.urdf.stem}", torque_limit=1.0)
    h = load_hand(desc)
    checker = SelfCollisionChecker(h)
    tip_frames = {t.frame for t in h.tips.values()}
    mid = np.array(report.preshape)
    zero = np.clip(0.0, h.lower, h.upper)
    for s in PRESHAPE_STEPS:  # from the middle of the ranges towards 0 (straight fingers)
        q = h.couple(s * mid + (1.0 - s) * zero)
        h.forward(q)
        worst: dict[tuple[str, str], float] = {}
        for key, d in zip(checker.names, checker.distances(broad_phase=False), strict=True):
            key = tuple(sorted(key))
            worst[key] = min(worst.get(key, np.inf), float(d))
        tips_apart = all(d >= 0.0 or not (set(k) & tip_frames) for k, d in worst.items())
        if tips_apart:
            break
    overlaps = tuple((a, b, d) for (a, b), d in sorted(worst.items()) if d < 0.0)
    at_base = pin.SE3.Identity()
    tips = np.array([h.tip_centre_world(f, at_base) for f in h.fingers])
    hold = tips.mean(axis=0)
    radii = np.array([h.tip(f).radius for f in h.fingers])
    reach = float(np.mean(np.linalg.norm(tips - hold, axis=1) - radii))
    step = OBJECT_RADIUS_STEP
    object_radius = max(step, math.ceil(reach / step - 1e-9) * step)
    opposing = report.opposing
    if opposing is None and len(h.fingers) >= 3:
        # no finger is called thumb: the one whose pad faces the others' pads the most
        poles = np.array([h.tip_pose_world(f, at_base).rotation @ h.tip(f).pole for f in h.fingers])
        facing = [
            float(poles[k] @ np.delete(poles, k, axis=0).mean(axis=0))
            for k in range(len(h.fingers))
        ]
        opposing = h.fingers[int(np.argmin(facing))]
    return replace(
        report,
        excluded_pairs=overlaps,
        hold_point=tuple(float(x) for x in hold),
        object_radius=object_radius,
        opposing=opposing,
        preshape=tuple(float(x) for x in q),
    )
