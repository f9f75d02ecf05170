"""Objects to grasp: spheres, cylinders and boxes with a pose, a mass and exact geometry.

Every object has its origin at its centre of mass and its own frame ("object frame"); the
pose puts that frame in the world: ``p_world = R p_object + position``, ``R`` built from
``rpy = (roll, pitch, yaw)`` [rad] as ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (the URDF
convention). A cylinder's axis is the object ``z`` axis; a box's edges are along the object
axes.

Geometry queries take points in the **world** frame, vectorised over a trailing axis of
size 3 (shape ``(..., 3)``), and are exact (no meshing):

- :meth:`GraspObject.signed_distance` [m], negative inside;
- :meth:`GraspObject.closest_point` on the surface;
- :meth:`GraspObject.normal_at`, the outward unit normal at that closest point;
- :meth:`GraspObject.surface_point`, where the ray from the origin along a direction exits;
- :meth:`GraspObject.curvature_tensor`, the surface's shape operator ``S`` [1/m] at that
  closest point (``uᵀ S u`` is the normal curvature along a tangent ``u``, > 0 where the
  surface bends away from the tangent plane as on a sphere), and
  :meth:`GraspObject.principal_curvatures`, its two eigenvalues in the tangent plane.
  Exact for the primitives: a sphere's is ``(I − n nᵀ)/r``, a cylinder's side
  ``(I − n nᵀ − ẑ ẑᵀ)/r``, a box's faces and a cylinder's caps are flat (0; an edge, where
  the curvature is a line mass, counts as flat too).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp.errors import ProblemFileError, UnknownNameError, ValidationError
from grasp.geometry.rotations import rpy_to_matrix
from grasp.plausibility import object_size

FloatArray = NDArray[np.float64]

#: Points closer than this to the surface [m] take the normal of the face they lie on.
_ON_SURFACE = 1e-12


def _points(name: str, value: ArrayLike) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ValidationError(name, np.shape(value), "an array of shape (..., 3)")
    if not np.all(np.isfinite(arr)):
        raise ValidationError(name, value, "finite coordinates in m")
    return arr


def _unit(v: FloatArray, fallback: FloatArray) -> FloatArray:
    """Normalise along the last axis; zero vectors become ``fallback``."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    safe = np.where(n > 0.0, n, 1.0)
    return np.where(n > 0.0, v / safe, fallback)


def _size(name: str, value: Any) -> float:
    """``value`` as an object size [m]: positive, at most 10 m (a "did you mean mm?" hint)."""
    out = check.positive(name, value, "m")
    object_size(name, out)
    return out


class GraspObject(ABC):
    """Common interface of the objects; concrete kinds are frozen dataclasses.

    Subclasses provide ``mass`` [kg], ``position`` [m] and ``rpy`` [rad] fields and the
    geometry in the object frame (``_signed_distance_local`` and friends).
    """

    shape: ClassVar[str]
    mass: float
    position: tuple[float, float, float]
    rpy: tuple[float, float, float]

    def _init_pose(self) -> None:
        object.__setattr__(self, "mass", check.nonnegative("mass", self.mass, "kg"))
        pos = check.vector("position", self.position, 3)
        rpy = check.vector("rpy", self.rpy, 3)
        object.__setattr__(self, "position", tuple(float(x) for x in pos))
        object.__setattr__(self, "rpy", tuple(float(x) for x in rpy))
        rot = rpy_to_matrix(rpy)
        rot.setflags(write=False)
        object.__setattr__(self, "_rotation", rot)

    # ----------------------------------------------------------------- pose
    @property
    def rotation(self) -> FloatArray:
        """3×3 rotation of the object frame in the world (columns: object axes in world)."""
        return self._rotation  # type: ignore[attr-defined]

    @property
    def origin_world(self) -> FloatArray:
        """Object origin (= centre of mass) in the world [m], as an array."""
        return np.array(self.position)

    @property
    def transform(self) -> FloatArray:
        """4×4 homogeneous transform object → world."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.position
        return T

    def to_object(self, p_world: ArrayLike) -> FloatArray:
        """World points ``(..., 3)`` [m] in the object frame."""
        p = _points("p_world", p_world)
        return (p - self.origin_world) @ self.rotation

    def to_world(self, p_object: ArrayLike) -> FloatArray:
        """Object-frame points ``(..., 3)`` [m] in the world frame."""
        p = _points("p_object", p_object)
        return p @ self.rotation.T + self.origin_world

    # ------------------------------------------------------------- geometry
    def signed_distance(self, p_world: ArrayLike) -> Any:
        """Exact signed distance [m] of world points ``(..., 3)`` to the surface (< 0 inside)."""
        out = self._signed_distance_local(self.to_object(p_world))
        return float(out) if np.ndim(out) == 0 else out

    def closest_point(self, p_world: ArrayLike) -> FloatArray:
        """The surface point [m, world] closest to each world point ``(..., 3)``."""
        c = self._closest_point_local(self.to_object(p_world))
        return self.to_world(c)

    def normal_at(self, p_world: ArrayLike) -> FloatArray:
        """Outward unit normal (world) at the surface point closest to each world point.

        Outside the object it is ``(p − c)/‖p − c‖`` with ``c`` the closest point, i.e. the
        gradient of the signed distance; inside or on the surface it is the normal of the
        face (or of the sphere/cylinder side) the closest point lies on.
        """
        p = self.to_object(p_world)
        c = self._closest_point_local(p)
        d = p - c
        dist = np.linalg.norm(d, axis=-1, keepdims=True)
        outside = self._signed_distance_local(p)[..., None] > _ON_SURFACE
        face = self._face_normal_local(p)
        n = np.where(outside & (dist > 0.0), d / np.where(dist > 0.0, dist, 1.0), face)
        return n @ self.rotation.T

    def surface_point(self, direction: ArrayLike) -> FloatArray:
        """Where the ray from the origin along ``direction`` (world, ``(..., 3)``) exits [m]."""
        d = _points("direction", direction) @ self.rotation
        d = _unit(d, np.array([0.0, 0.0, 1.0]))
        t = self._ray_exit_local(d)
        return self.to_world(d * t[..., None])

    def support_distance(self, direction: ArrayLike) -> Any:
        """Extent of the object along ``direction`` (world): ``max (x − o)·d̂`` over it [m]."""
        d = _unit(_points("direction", direction) @ self.rotation, np.array([0.0, 0.0, 1.0]))
        out = self._support_local(d)
        return float(out) if np.ndim(out) == 0 else out

    def curvature_tensor(self, p_world: ArrayLike) -> FloatArray:
        """Shape operator ``S`` [1/m], world axes, at the surface point closest to each point.

        A symmetric ``(..., 3, 3)`` tensor in the tangent plane (``S n = 0``): the normal
        curvature along a unit tangent ``u`` is ``uᵀ S u`` [1/m], positive where the surface
        curves away from its tangent plane (convex), negative in a hollow.
        """
        s = self._curvature_local(self.to_object(p_world))
        r = self.rotation
        return r @ s @ r.T

    def principal_curvatures(self, p_world: ArrayLike) -> FloatArray:
        """Principal curvatures ``(κ1, κ2)`` [1/m], ``κ1 ≥ κ2``, at the closest surface point.

        The eigenvalues of :meth:`curvature_tensor` in the tangent plane (> 0 convex).
        """
        s = self.curvature_tensor(p_world)
        n = self.normal_at(p_world)
        return tangent_eigenvalues(s, n)

    def _curvature_local(self, p: FloatArray) -> FloatArray:
        """Shape operator in the object frame at the closest point (default: flat)."""
        return np.zeros(p.shape[:-1] + (3, 3))

    @property
    def inertia_world(self) -> FloatArray:
        """Inertia about the COM in world axes, ``R I Rᵀ`` [kg·m²]."""
        return self.rotation @ self.inertia @ self.rotation.T

    @property
    @abstractmethod
    def inertia(self) -> FloatArray:
        """3×3 inertia about the COM (the origin), object frame [kg·m²], solid and uniform."""

    @property
    @abstractmethod
    def bounding_radius(self) -> float:
        """Radius of the smallest origin-centred sphere containing the object [m]."""

    @abstractmethod
    def _signed_distance_local(self, p: FloatArray) -> FloatArray: ...

    @abstractmethod
    def _closest_point_local(self, p: FloatArray) -> FloatArray: ...

    @abstractmethod
    def _face_normal_local(self, p: FloatArray) -> FloatArray: ...

    @abstractmethod
    def _ray_exit_local(self, d: FloatArray) -> FloatArray: ...

    @abstractmethod
    def _support_local(self, d: FloatArray) -> FloatArray: ...


@dataclass(frozen=True)
class Sphere(GraspObject):
    """A solid sphere.

    Attributes:
        radius: Radius [m], > 0.
        mass: Mass [kg], ≥ 0.
        position: Centre in the world [m].
        rpy: Orientation (roll, pitch, yaw) [rad].
    """

    radius: float
    mass: float = 0.0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _rotation: FloatArray = field(init=False, repr=False, compare=False)

    shape: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _size("radius", self.radius))
        self._init_pose()

    @property
    def inertia(self) -> FloatArray:
        """``(2/5) m r²`` on the diagonal [kg·m²]."""
        return np.eye(3) * (0.4 * self.mass * self.radius**2)

    @property
    def bounding_radius(self) -> float:
        """The radius [m]."""
        return self.radius

    def _signed_distance_local(self, p: FloatArray) -> FloatArray:
        return np.linalg.norm(p, axis=-1) - self.radius

    def _closest_point_local(self, p: FloatArray) -> FloatArray:
        return self.radius * self._face_normal_local(p)

    def _face_normal_local(self, p: FloatArray) -> FloatArray:
        return _unit(p, np.array([0.0, 0.0, 1.0]))

    def _ray_exit_local(self, d: FloatArray) -> FloatArray:
        return np.full(d.shape[:-1], self.radius)

    def _support_local(self, d: FloatArray) -> FloatArray:
        return np.full(d.shape[:-1], self.radius)

    def _curvature_local(self, p: FloatArray) -> FloatArray:
        n = self._face_normal_local(p)
        return (np.eye(3) - n[..., :, None] * n[..., None, :]) / self.radius


@dataclass(frozen=True)
class Cylinder(GraspObject):
    """A solid circular cylinder with its axis along the object ``z`` axis, centred.

    Attributes:
        radius: Radius [m], > 0.
        height: Full height along z [m], > 0 (the caps are at ``z = ±height/2``).
        mass: Mass [kg], ≥ 0.
        position: Centre in the world [m].
        rpy: Orientation (roll, pitch, yaw) [rad].
    """

    radius: float
    height: float
    mass: float = 0.0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _rotation: FloatArray = field(init=False, repr=False, compare=False)

    shape: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _size("radius", self.radius))
        object.__setattr__(self, "height", _size("height", self.height))
        self._init_pose()

    @property
    def inertia(self) -> FloatArray:
        """``diag(m(3r²+h²)/12, m(3r²+h²)/12, m r²/2)`` [kg·m²]."""
        m, r, h = self.mass, self.radius, self.height
        ixx = m * (3.0 * r * r + h * h) / 12.0
        return np.diag([ixx, ixx, 0.5 * m * r * r])

    @property
    def bounding_radius(self) -> float:
        """``√(r² + (h/2)²)`` [m]."""
        return math.hypot(self.radius, 0.5 * self.height)

    def _parts(self, p: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        rho = np.hypot(p[..., 0], p[..., 1])
        return rho, rho - self.radius, np.abs(p[..., 2]) - 0.5 * self.height

    def _radial(self, p: FloatArray) -> FloatArray:
        xy = np.concatenate([p[..., :2], np.zeros(p.shape[:-1] + (1,))], axis=-1)
        return _unit(xy, np.array([1.0, 0.0, 0.0]))

    def _signed_distance_local(self, p: FloatArray) -> FloatArray:
        _, dr, dz = self._parts(p)
        inside = np.minimum(np.maximum(dr, dz), 0.0)
        outside = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
        return inside + outside

    def _closest_point_local(self, p: FloatArray) -> FloatArray:
        rho, dr, dz = self._parts(p)
        h = 0.5 * self.height
        radial = self._radial(p)
        z = p[..., 2]
        # Outside: the closest point of the solid (clamp), which lies on the surface.
        c_out = radial * np.minimum(rho, self.radius)[..., None]
        c_out[..., 2] = np.clip(z, -h, h)
        # Inside: move to the nearer of the side and the cap.
        to_side = dr >= dz
        c_side = radial * self.radius
        c_side[..., 2] = z
        c_cap = p.copy()
        c_cap[..., 2] = np.where(z >= 0.0, h, -h)
        c_in = np.where(to_side[..., None], c_side, c_cap)
        inside = (dr <= 0.0) & (dz <= 0.0)
        return np.where(inside[..., None], c_in, c_out)

    def _face_normal_local(self, p: FloatArray) -> FloatArray:
        _, dr, dz = self._parts(p)
        cap = np.zeros(p.shape)
        cap[..., 2] = np.where(p[..., 2] >= 0.0, 1.0, -1.0)
        return np.where((dr >= dz)[..., None], self._radial(p), cap)

    def _ray_exit_local(self, d: FloatArray) -> FloatArray:
        rho = np.hypot(d[..., 0], d[..., 1])
        az = np.abs(d[..., 2])
        with np.errstate(divide="ignore"):
            t_side = np.where(rho > 0.0, self.radius / np.where(rho > 0, rho, 1.0), np.inf)
            t_cap = np.where(az > 0.0, 0.5 * self.height / np.where(az > 0, az, 1.0), np.inf)
        return np.minimum(t_side, t_cap)

    def _support_local(self, d: FloatArray) -> FloatArray:
        rho = np.hypot(d[..., 0], d[..., 1])
        return self.radius * rho + 0.5 * self.height * np.abs(d[..., 2])

    def _curvature_local(self, p: FloatArray) -> FloatArray:
        # The side bends around the axis only; a cap is flat. The closest point is on the
        # side when it is at the radius and strictly between the caps (a rim counts as flat).
        c = self._closest_point_local(p)
        rho = np.hypot(c[..., 0], c[..., 1])
        h = 0.5 * self.height
        tol = 1e-12 * max(self.radius, h)
        side = (np.abs(rho - self.radius) <= tol) & (np.abs(c[..., 2]) < h - tol)
        t = np.stack([-c[..., 1], c[..., 0], np.zeros(c.shape[:-1])], axis=-1)
        t = _unit(t, np.array([0.0, 1.0, 0.0]))
        s = t[..., :, None] * t[..., None, :] / self.radius
        return np.where(side[..., None, None], s, 0.0)


@dataclass(frozen=True)
class Box(GraspObject):
    """A solid rectangular box, centred, edges along the object axes.

    Attributes:
        size: Full edge lengths ``(lx, ly, lz)`` [m], each > 0.
        mass: Mass [kg], ≥ 0.
        position: Centre in the world [m].
        rpy: Orientation (roll, pitch, yaw) [rad].
    """

    size: tuple[float, float, float]
    mass: float = 0.0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _rotation: FloatArray = field(init=False, repr=False, compare=False)

    shape: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        size = check.vector("size", self.size, 3)
        for i, s in enumerate(size):
            _size(f"size[{i}]", s)
        object.__setattr__(self, "size", tuple(float(s) for s in size))
        self._init_pose()

    @property
    def half_extents(self) -> FloatArray:
        """Half edge lengths [m]."""
        return 0.5 * np.array(self.size)

    @property
    def inertia(self) -> FloatArray:
        """``(m/12) diag(ly²+lz², lx²+lz², lx²+ly²)`` [kg·m²]."""
        lx, ly, lz = self.size
        return (self.mass / 12.0) * np.diag(
            [ly * ly + lz * lz, lx * lx + lz * lz, lx * lx + ly * ly]
        )

    @property
    def bounding_radius(self) -> float:
        """Half the diagonal [m]."""
        return float(np.linalg.norm(self.half_extents))

    def _signed_distance_local(self, p: FloatArray) -> FloatArray:
        q = np.abs(p) - self.half_extents
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        inside = np.minimum(np.max(q, axis=-1), 0.0)
        return outside + inside

    def _closest_point_local(self, p: FloatArray) -> FloatArray:
        h = self.half_extents
        q = np.abs(p) - h
        c_out = np.clip(p, -h, h)
        # Inside: push the coordinate of the nearest face out to it.
        k = np.argmax(q, axis=-1)
        onehot = np.eye(3, dtype=bool)[k]
        sign = np.where(p >= 0.0, 1.0, -1.0)
        c_in = np.where(onehot, sign * h, p)
        inside = np.all(q <= 0.0, axis=-1)
        return np.where(inside[..., None], c_in, c_out)

    def _face_normal_local(self, p: FloatArray) -> FloatArray:
        q = np.abs(p) - self.half_extents
        k = np.argmax(q, axis=-1)
        sign = np.where(p >= 0.0, 1.0, -1.0)
        return np.eye(3)[k] * sign

    def _ray_exit_local(self, d: FloatArray) -> FloatArray:
        ad = np.abs(d)
        with np.errstate(divide="ignore"):
            t = np.where(ad > 0.0, self.half_extents / np.where(ad > 0, ad, 1.0), np.inf)
        return np.min(t, axis=-1)

    def _support_local(self, d: FloatArray) -> FloatArray:
        return np.abs(d) @ self.half_extents


def tangent_eigenvalues(s: FloatArray, n: FloatArray) -> FloatArray:
    """Eigenvalues ``(κ1 ≥ κ2)`` of symmetric tensors ``s`` (..., 3, 3) on the planes ⟂ ``n``."""
    n = _unit(np.asarray(n, dtype=float), np.array([0.0, 0.0, 1.0]))
    helper = np.where(
        (np.abs(n[..., :1]) < 0.9), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    )
    t1 = _unit(np.cross(n, helper), np.array([1.0, 0.0, 0.0]))
    t2 = np.cross(n, t1)
    a = np.einsum("...i,...ij,...j->...", t1, s, t1)
    b = np.einsum("...i,...ij,...j->...", t1, s, t2)
    c = np.einsum("...i,...ij,...j->...", t2, s, t2)
    mean = 0.5 * (a + c)
    rad = np.sqrt(0.25 * (a - c) ** 2 + b * b)
    return np.stack([mean + rad, mean - rad], axis=-1)


#: Object kinds by their ``[object] shape`` name.
SHAPES: dict[str, type[GraspObject]] = {"sphere": Sphere, "cylinder": Cylinder, "box": Box}

_SIZE_KEYS = {"sphere": ("radius",), "cylinder": ("radius", "height"), "box": ("size",)}
_COMMON_KEYS = ("shape", "mass", "position", "rpy")


#: Keys of ``shape = "mesh"`` besides the common ones (:class:`grasp.geometry.mesh.MeshObject`).
MESH_KEYS = ("file", "scale", "units", "density", "repair")
#: Every ``[object] shape``: the primitives and ``"mesh"``.
SHAPE_NAMES = (*SHAPES, "mesh")


def object_from_dict(
    d: Mapping[str, Any], key_prefix: str = "object", base_dir: Any = None
) -> GraspObject:
    """Build an object from an ``[object]`` table of a problem file (docs/formats.md).

    Keys: ``shape`` (``"sphere"``, ``"cylinder"``, ``"box"``, ``"mesh"``); ``radius`` [m]
    (sphere, cylinder); ``height`` [m] (cylinder); ``size = [lx, ly, lz]`` [m] (box); ``mass``
    [kg, default 0]; ``position`` [m] and ``rpy`` [rad] (default zeros). A mesh takes
    ``file`` (relative to ``base_dir``), ``scale``, ``units``, ``repair`` and one of
    ``mass`` and ``density`` [kg/m³] (:meth:`grasp.geometry.mesh.MeshObject.from_file`).

    Args:
        d: The table.
        key_prefix: Dotted path of the table, used in error messages (``"object"``).
        base_dir: Folder a mesh's relative ``file`` is read from (the problem file's;
            default: the working directory).

    Raises:
        ProblemFileError: a key is missing, unexpected, or has a bad value, or the mesh file
            fails a check of :class:`grasp.errors.MeshError`; ``.key`` names the key.
        UnknownNameError: the shape is not one of :data:`SHAPE_NAMES`.
    """
    if not isinstance(d, Mapping):
        raise ProblemFileError(f"expected a table, got {type(d).__name__}", key=key_prefix)
    if "shape" not in d:
        raise ProblemFileError(
            f"missing key 'shape' (one of {', '.join(SHAPE_NAMES)})", key=f"{key_prefix}.shape"
        )
    shape = d["shape"]
    if not isinstance(shape, str) or shape.strip().lower() not in SHAPE_NAMES:
        raise UnknownNameError("object shape", shape, SHAPE_NAMES, key=f"{key_prefix}.shape")
    shape = shape.strip().lower()
    if shape == "mesh":
        return _mesh_from_dict(d, key_prefix, base_dir)
    allowed = _SIZE_KEYS[shape] + _COMMON_KEYS
    for key in d:
        if key not in allowed:
            raise ProblemFileError(
                f"unexpected key {key!r} for a {shape}; allowed: {', '.join(allowed)}",
                key=f"{key_prefix}.{key}",
            )
    for key in _SIZE_KEYS[shape]:
        if key not in d:
            raise ProblemFileError(
                f"missing key {key!r} (a {shape} needs {', '.join(_SIZE_KEYS[shape])})",
                key=f"{key_prefix}.{key}",
            )
    kwargs = {k: d[k] for k in allowed if k in d and k != "shape"}
    try:
        return SHAPES[shape](**kwargs)
    except ValidationError as exn:
        key = exn.name.split("[")[0]
        raise ProblemFileError(str(exn), key=f"{key_prefix}.{key}") from exn


def _mesh_from_dict(d: Mapping[str, Any], key_prefix: str, base_dir: Any) -> GraspObject:
    """``shape = "mesh"``: the file relative to ``base_dir``; errors at their keys."""
    from pathlib import Path

    from grasp.errors import MeshError
    from grasp.geometry.mesh import MeshObject

    allowed = ("file", *MESH_KEYS[1:], *_COMMON_KEYS)
    for key in d:
        if key not in allowed:
            raise ProblemFileError(
                f"unexpected key {key!r} for a mesh; allowed: {', '.join(allowed)}",
                key=f"{key_prefix}.{key}",
            )
    if not isinstance(d.get("file"), str) or not d["file"].strip():
        raise ProblemFileError(
            'a mesh needs file = "NAME.obj" (OBJ, STL, PLY or GLB, relative to the problem file)',
            key=f"{key_prefix}.file",
        )
    path = Path(d["file"])
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not isinstance(d.get("repair", False), bool):
        raise ProblemFileError(
            f"expected true or false, got {d['repair']!r}", key=f"{key_prefix}.repair"
        )
    kwargs = {
        k: d[k]
        for k in ("mass", "density", "scale", "units", "repair", "position", "rpy")
        if k in d
    }
    try:
        return MeshObject.from_file(path, **kwargs)
    except MeshError as exn:
        raise ProblemFileError(str(exn), key=f"{key_prefix}.file") from exn
    except ValidationError as exn:
        key = "mass" if exn.name.startswith("mass,") else exn.name.split("[")[0]
        raise ProblemFileError(str(exn), key=f"{key_prefix}.{key}") from exn
