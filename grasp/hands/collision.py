"""Link-object collision checking with the hand's collision geometry (coal, through pin 4.1).

pin 4.1 from pip ships coal (the successor of hpp-fcl) and builds ``pin.GeometryModel``
collision models from URDF ``<collision>`` elements. This module measures the **signed
distance** [m] (> 0 apart, < 0 penetrating: minus the penetration depth, coal's GJK/EPA)
between each piece of a hand's collision geometry and the object, at a configuration ``q``:

- **links**: the collision model of :func:`grasp.hands.registry.load_models` (Allegro: the
  URDF's boxes; hands built in code: :func:`grasp.hands.builtin.collision_model`). A mesh
  is replaced by its convex hull, which contains it (conservative). Geometry attached to a
  fingertip frame is dropped: the mounted tip replaces it;
- **tips**: each finger's *mounted* tip (:class:`grasp.hands.hand.MountedTip`): a sphere of
  its radius at its centre, or a capsule (radius, length, axis) for a hemicylinder. The
  tips of the *contacting* fingers are left out: their contact with the object is the gap
  of :mod:`grasp.hands.kinematics`.

The object is the exact coal primitive (``coal.Sphere``, ``coal.Cylinder``, ``coal.Box``);
a :class:`grasp.geometry.MeshObject` is its convex pieces (``coal.Convex`` each,
:attr:`~grasp.geometry.MeshObject.convex_pieces`: the mesh itself when convex, else a CoACD
decomposition whose union contains the solid), and a link's distance is its least over the
pieces (inside a piece it is that piece's penetration).

**Self collisions** (:class:`SelfCollisionChecker`, :func:`self_clearances`): the same
pieces, with every finger's mounted tip, against each other (link-link, finger-palm,
tip-link, tip-tip), leaving out pairs on one joint or on a joint and its parent (they meet
at the joint by construction).

:func:`link_clearances` is the user-facing query; :class:`CollisionChecker` is what
placement uses (distances and their Jacobians at the hand's current forward kinematics).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from grasp.errors import ValidationError
from grasp.geometry import Box, Cylinder, GraspObject, MeshObject, Sphere, skew
from grasp.hands.hand import Hand, MountedTip, as_pose, load_hand

FloatArray = NDArray[np.float64]

#: A link may enter the object by at most this much in a placed grasp [m].
PENETRATION_TOLERANCE = 1e-3


@dataclass(frozen=True)
class LinkShape:
    """One piece of collision geometry on the hand.

    Attributes:
        link: The link it belongs to (the URDF link, or a fingertip frame for a tip).
        joint_id: The joint that carries it (0: the base).
        placement: Its pose in that joint's frame.
        geometry: The coal shape.
        finger: The finger whose mounted tip it is, or None for a link.
    """

    link: str
    joint_id: int
    placement: pin.SE3
    geometry: Any
    finger: str | None = None


def _link_name(geometry_name: str) -> str:
    """Pinocchio names a link's collision elements ``<link>_<k>``; strip the ``_<k>``."""
    base, sep, tail = geometry_name.rpartition("_")
    return base if sep and tail.isdigit() else geometry_name


def _convex(geometry: Any) -> Any:
    """A shape coal can compute a signed distance for: meshes become their convex hull.

    The hull is built from the mesh's vertices (``coal.Convex.convexHull``, qhull), keeping
    only the hull's own vertices. ``BVHModel.buildConvexRepresentation`` is not used: it keeps
    every vertex of the mesh, interior ones included, and coal's hill-climbing support search
    started on an interior vertex stops there, so its distances came out centimetres wrong
    and depended on the order of the two shapes.
    """
    if isinstance(geometry, coal.BVHModelBase):
        points = coal.StdVec_Vec3s()
        for v in np.asarray(geometry.vertices(), dtype=float):
            points.append(v)
        return coal.Convex.convexHull(points, False, "")
    return geometry


def _links(hand_name: Any) -> tuple[LinkShape, ...]:
    """The non-tip collision geometry of a hand (a name or record; computed once per model)."""
    from grasp.hands.registry import hand as describe
    from grasp.hands.registry import model_key

    desc = describe(hand_name)
    return _links_of(desc.name, model_key(desc), tuple(desc.fingers.values()), desc.replaces_tips)


@cache
def _links_of(
    hand_name: str, key: tuple, tip_frames: tuple[str, ...], replaced: tuple[str, ...]
) -> tuple[LinkShape, ...]:
    from grasp.hands.registry import _load_source

    model, collision, _ = _load_source(*key, True)
    if collision is None:  # pragma: no cover - every registered hand has one
        return ()
    dropped = set(tip_frames) | set(replaced)
    out = []
    for g in collision.geometryObjects:
        if model.frames[g.parentFrame].name in dropped:
            continue
        out.append(
            LinkShape(
                _link_name(g.name), int(g.parentJoint), pin.SE3(g.placement), _convex(g.geometry)
            )
        )
    return tuple(out)


#: A capsule's axis in its own frame.
_Z = np.array([0.0, 0.0, 1.0])


def tip_shape(hand: Hand, tip: MountedTip) -> LinkShape:
    """The mounted tip as collision geometry: a sphere, or a capsule for a hemicylinder."""
    frame = hand.model.frames[tip.frame_id]
    if tip.shape == "hemicylinder":
        geometry = coal.Capsule(tip.radius, float(tip.length))
        local = pin.SE3(pin.Quaternion.FromTwoVectors(_Z, tip.axis).matrix(), tip.offset)
    else:
        geometry = coal.Sphere(tip.radius)
        local = pin.SE3(np.eye(3), tip.offset)
    return LinkShape(
        tip.frame, int(frame.parentJoint), frame.placement * local, geometry, tip.finger
    )


def _convex_piece(vertices: FloatArray, faces: FloatArray) -> Any:
    """A ``coal.Convex`` of a convex piece: the hull of its vertices (qhull, as :func:`_convex`).

    The faces are not needed: the hull is rebuilt so that coal's support search sees only
    hull vertices with their hull neighbours (see :func:`_convex`).
    """
    points = coal.StdVec_Vec3s()
    for p in np.asarray(vertices, dtype=float):
        points.append(p)
    return coal.Convex.convexHull(points, False, "")


def object_pieces(obj: GraspObject) -> tuple[tuple[Any, Any], ...]:
    """``(coal shape, coal.Transform3s)`` of each convex piece of an object in the world.

    One piece for a primitive (:func:`object_geometry`); a mesh's convex pieces.
    """
    if not isinstance(obj, MeshObject):
        return (object_geometry(obj),)
    tf = coal.Transform3s(np.array(obj.rotation), obj.origin_world)
    return tuple((_convex_piece(v, f), tf) for v, f in obj.convex_pieces)


def object_geometry(obj: GraspObject) -> tuple[Any, Any]:
    """``(coal shape, coal.Transform3s)`` of an object in the world (a mesh: its hull)."""
    if isinstance(obj, MeshObject):
        from grasp.geometry.mesh import _hull

        return _convex_piece(*_hull(obj.vertices)), coal.Transform3s(
            np.array(obj.rotation), obj.origin_world
        )
    if isinstance(obj, Sphere):
        shape = coal.Sphere(obj.radius)
    elif isinstance(obj, Cylinder):
        shape = coal.Cylinder(obj.radius, obj.height)  # axis along its z, like ours
    elif isinstance(obj, Box):
        shape = coal.Box(*obj.size)
    else:
        raise ValidationError("obj", obj, "a Sphere, Cylinder, Box or MeshObject")
    return shape, coal.Transform3s(np.array(obj.rotation), obj.origin_world)


class CollisionChecker:
    """Signed distances of a hand's links (and non-contacting tips) to one object.

    Args:
        hand: The hand.
        obj: The object, posed in the world.
        base_pose: Hand base → world.
        contact_fingers: Fingers in contact: their tips are left out.

    Distances use the hand's current forward kinematics (call ``hand.forward(q)`` first).
    """

    def __init__(
        self, hand: Hand, obj: GraspObject, base_pose: pin.SE3, contact_fingers: Iterable[str] = ()
    ) -> None:
        self.hand = hand
        self.base_pose = base_pose
        contact = set(contact_fingers)
        tips = [tip_shape(hand, hand.tip(f)) for f in hand.fingers if f not in contact]
        self.shapes: tuple[LinkShape, ...] = _links(hand.description) + tuple(tips)
        self.links: tuple[str, ...] = tuple(s.link for s in self.shapes)
        self._pieces = object_pieces(obj)
        self._request = coal.DistanceRequest()
        self._request.enable_signed_distance = True

    def _distance(self, shape: LinkShape) -> tuple[float, FloatArray, FloatArray, pin.SE3]:
        data = self.hand.data
        oMg_base = data.oMi[shape.joint_id] * shape.placement
        oMg = self.base_pose * oMg_base
        tf = coal.Transform3s(oMg.rotation, oMg.translation)
        found = []
        for piece, piece_tf in self._pieces:  # a mesh: the least over its convex pieces
            result = coal.DistanceResult()
            d = coal.distance(shape.geometry, tf, piece, piece_tf, self._request, result)
            found.append((float(d), result))
        d, result = min(found, key=lambda item: item[0])
        return d, np.array(result.getNearestPoint1()), np.array(result.normal), oMg_base

    def distances(self) -> FloatArray:
        """Signed distance [m] of each shape (order of :attr:`shapes`) to the object."""
        return np.array([self._distance(s)[0] for s in self.shapes])

    def distances_and_jacobian(self) -> tuple[FloatArray, FloatArray]:
        """The distances and their Jacobian ``∂d/∂q`` (n_shapes × nv).

        The witness point ``p`` on the link moves with the link; coal's normal ``n`` points
        from the link to the object, so ``∂d = −nᵀ J_p ∂q`` whether apart or penetrating.
        """
        h, T = self.hand, self.base_pose
        model, data = h.model, h.data
        Rb = T.rotation
        ds, rows = [], []
        for s in self.shapes:
            d, p_world, n, _ = self._distance(s)
            ds.append(d)
            if s.joint_id == 0:
                rows.append(np.zeros(h.nq))
                continue
            J = np.reshape(
                pin.getJointJacobian(model, data, s.joint_id, pin.LOCAL_WORLD_ALIGNED), (6, h.nq)
            )
            o_b = data.oMi[s.joint_id].translation
            p_b = T.actInv(p_world)
            Jp = Rb @ (J[:3] - skew(p_b - o_b) @ J[3:])
            rows.append(-(n @ Jp))
        return np.array(ds), np.array(rows).reshape(-1, h.nq)

    def witnesses(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Each shape's signed distance [m], witness point on it [m, world] and coal normal.

        The normal points from the shape to the object (world axes). A rigid motion of the
        base by ``(δp, δθ)`` (world axes) moves the witness ``p`` by ``δp + δθ × (p − p_b)``
        and changes the distance by ``−nᵀ`` of that: what a caller that moves the base
        (grasp synthesis) needs besides :meth:`distances_and_jacobian`'s ``∂d/∂q``.
        """
        out = [self._distance(s)[:3] for s in self.shapes]
        d = np.array([o[0] for o in out])
        p = np.array([o[1] for o in out]).reshape(-1, 3)
        n = np.array([o[2] for o in out]).reshape(-1, 3)
        return d, p, n


def link_clearances(
    hand: Hand | str,
    q: ArrayLike,
    obj: GraspObject,
    base_pose: Any = None,
    *,
    fingers: Iterable[str] | str | None = None,
) -> dict[str, float]:
    """Signed distance [m] of each hand link to ``obj`` at ``q`` (< 0: the link is inside).

    Args:
        hand: A :class:`Hand` or registry name (default tips).
        q: Joint configuration, Pinocchio order [rad or m].
        obj: The object, posed in the world.
        base_pose: Hand base → world (see :func:`grasp.hands.hand.as_pose`); default identity.
        fingers: The fingers in contact: their tips are left out (their contact is the gap).
            None: all the hand's fingers (only the links are reported); ``()``: none.

    Returns:
        Link name → least signed distance of its collision geometry [m]. The tips of
        non-contacting fingers appear under their tip frame's name (e.g. ``link_11.0_tip``).
    """
    from grasp.hands.kinematics import _fingers

    h = load_hand(hand) if isinstance(hand, str) else hand
    if fingers is None:
        contact: tuple[str, ...] = h.fingers
    else:
        chosen = (fingers,) if isinstance(fingers, str) else tuple(fingers)
        contact = _fingers(h, chosen) if chosen else ()
    checker = CollisionChecker(h, obj, as_pose(base_pose), contact)
    h.forward(q)
    out: dict[str, float] = {}
    for link, d in zip(checker.links, checker.distances(), strict=True):
        out[link] = min(out.get(link, np.inf), float(d))
    return out


#: Pairs whose bounding spheres are farther apart than this [m] are not measured (their
#: distance is then at least this: no hinge of the placement acts on them).
SELF_BROAD_PHASE = 0.01


def _adjacent(model: pin.Model, a: int, b: int) -> bool:
    """Same joint, or joint and its parent: their links meet at the joint (not a collision)."""
    return a == b or int(model.parents[a]) == b or int(model.parents[b]) == a


class SelfCollisionChecker:
    """Signed distances between the hand's own pieces: link-link, finger-palm, tip-link.

    The pieces are the hand's collision geometry (:func:`_links`) and every finger's
    mounted tip (:func:`tip_shape`). Pairs on the same joint or on a joint and its parent
    are left out (they meet at the joint by construction); so are pairs on the base alone
    and the pairs of links the hand's record excludes (``excluded_pairs``, like an SRDF
    ``disable_collisions``).
    Distances use the hand's current forward kinematics (call ``hand.forward(q)`` first).

    Attributes:
        shapes: The pieces.
        pairs: Index pairs into ``shapes`` that are checked.
        names: ``(link_a, link_b)`` of each pair.
    """

    def __init__(self, hand: Hand) -> None:
        self.hand = hand
        tips = [tip_shape(hand, hand.tip(f)) for f in hand.fingers]
        self.shapes: tuple[LinkShape, ...] = _links(hand.description) + tuple(tips)
        model = hand.model
        excluded = set(hand.description.excluded_pairs)
        self.pairs = tuple(
            (i, j)
            for i in range(len(self.shapes))
            for j in range(i + 1, len(self.shapes))
            if not _adjacent(model, self.shapes[i].joint_id, self.shapes[j].joint_id)
            and tuple(sorted((self.shapes[i].link, self.shapes[j].link))) not in excluded
        )
        self.names = tuple((self.shapes[i].link, self.shapes[j].link) for i, j in self.pairs)
        self._bounds = []
        for s in self.shapes:
            s.geometry.computeLocalAABB()
            self._bounds.append((np.array(s.geometry.aabb_center), float(s.geometry.aabb_radius)))
        self._radii = np.array([r for _, r in self._bounds])
        self._joint_of = np.array([sh.joint_id for sh in self.shapes], dtype=int)
        self._first = np.array([i for i, _ in self.pairs], dtype=int)
        self._second = np.array([j for _, j in self.pairs], dtype=int)
        self._request = coal.DistanceRequest()
        self._request.enable_signed_distance = True

    def _poses(self) -> list[pin.SE3]:
        data = self.hand.data
        return [data.oMi[s.joint_id] * s.placement for s in self.shapes]

    def distances_and_jacobian(self, broad_phase: bool = True) -> tuple[FloatArray, FloatArray]:
        """Each pair's signed distance [m] and its Jacobian ``∂d/∂q`` (n_pairs × nv).

        Base frame quantities (the distances do not depend on the base pose). With the
        witness points ``p_a``, ``p_b`` and coal's normal ``n`` (from a to b),
        ``∂d = nᵀ (J_b(p_b) − J_a(p_a)) ∂q``. Pairs the broad phase skips get
        their bounding spheres' gap (a lower bound, more than :data:`SELF_BROAD_PHASE`) and a
        zero row; ``broad_phase=False`` measures every pair.
        """
        h = self.hand
        poses = self._poses()
        centres = np.array([M.act(c) for M, (c, _) in zip(poses, self._bounds, strict=True)])
        nq = h.nq
        ds = np.empty(len(self.pairs))
        rows = np.zeros((len(self.pairs), nq))
        if not self.pairs:
            return ds, rows
        gaps = (
            np.linalg.norm(centres[self._first] - centres[self._second], axis=1)
            - self._radii[self._first]
            - self._radii[self._second]
        )
        ds[:] = gaps
        todo = np.flatnonzero(gaps <= SELF_BROAD_PHASE) if broad_phase else np.arange(len(gaps))
        if not len(todo):
            return ds, rows
        # the narrow phase: coal per pair; its rows after, for all pairs at once
        normals = np.empty((len(todo), 3))
        points_a, points_b = np.empty((len(todo), 3)), np.empty((len(todo), 3))
        request, result = self._request, coal.DistanceResult()
        transforms = [coal.Transform3s(M.rotation, M.translation) for M in poses]
        for row, k in enumerate(todo):
            i, j = self.pairs[k]
            result.clear()
            ds[k] = coal.distance(
                self.shapes[i].geometry,
                transforms[i],
                self.shapes[j].geometry,
                transforms[j],
                request,
                result,
            )
            normals[row] = result.normal
            points_a[row] = result.getNearestPoint1()
            points_b[row] = result.getNearestPoint2()
        rows[todo] = self._rows(normals, points_a, points_b, todo)
        return ds, rows

    def _rows(
        self, n: FloatArray, p_a: FloatArray, p_b: FloatArray, todo: NDArray[np.intp]
    ) -> FloatArray:
        """``nᵀ (J_b(p_b) − J_a(p_a))`` of the measured pairs (n_todo × nv).

        A point ``p`` on joint ``j`` moves with ``v_p = v_o + ω × (p − o)``, so
        ``nᵀ J(p) = nᵀ J_v − (n × (p − o))ᵀ J_ω`` (the triple product), with the joint's
        LOCAL_WORLD_ALIGNED Jacobian ``[J_v; J_ω]`` at its origin ``o``. The base (joint 0)
        does not move.
        """
        h = self.hand
        model, data = h.model, h.data
        jac, origin = self._joint_jacobians(model, data, h.nq)
        a = self._joint_of[self._first[todo]]
        b = self._joint_of[self._second[todo]]

        def side(j: NDArray[np.intp], p: FloatArray) -> FloatArray:
            c = np.cross(n, p - origin[j])
            return np.einsum("ki,kiq->kq", n, jac[j, :3]) - np.einsum("ki,kiq->kq", c, jac[j, 3:])

        return side(b, p_b) - side(a, p_a)

    @staticmethod
    def _joint_jacobians(model: pin.Model, data: Any, nq: int) -> tuple[FloatArray, FloatArray]:
        """Every joint's Jacobian and origin at the current forward kinematics.

        ``(J, o)``: LOCAL_WORLD_ALIGNED Jacobians (njoints × 6 × nv; joint 0: zeros) and the
        joints' origins (njoints × 3).
        """
        jac = np.zeros((model.njoints, 6, nq))
        origin = np.zeros((model.njoints, 3))
        for j in range(1, model.njoints):
            jac[j] = np.reshape(
                pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED), (6, nq)
            )
            origin[j] = data.oMi[j].translation
        return jac, origin

    def distances(self, broad_phase: bool = True) -> FloatArray:
        """Each pair's signed distance [m] (see :meth:`distances_and_jacobian`)."""
        return self.distances_and_jacobian(broad_phase)[0]


def self_clearances(hand: Hand | str, q: ArrayLike) -> dict[tuple[str, str], float]:
    """Signed distance [m] between the hand's own pieces at ``q`` (< 0: they overlap).

    Returns:
        ``(link_a, link_b)`` → least signed distance over their pieces, for every pair of
        :class:`SelfCollisionChecker` (each measured). Mounted tips appear under their tip
        frame's name.
    """
    h = load_hand(hand) if isinstance(hand, str) else hand
    h.forward(q)
    checker = SelfCollisionChecker(h)
    out: dict[tuple[str, str], float] = {}
    for key, d in zip(checker.names, checker.distances(broad_phase=False), strict=True):
        out[key] = min(out.get(key, np.inf), float(d))
    return out
