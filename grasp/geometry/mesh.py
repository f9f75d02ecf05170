"""Triangle-mesh objects: :class:`MeshObject`, with the interface of the primitives.

A :class:`MeshObject` is a closed (watertight), outward-wound triangle mesh of a uniform
solid. Its origin is its centre of mass: the vertices given are shifted by minus the
centroid of the solid (kept as :attr:`MeshObject.file_com`). Mass, centre of mass and
inertia come from the divergence theorem over the triangles (signed tetrahedra from the
origin, the formulas trimesh's mass properties use too); the pose is that of every object
(``p_world = R p_object + position``, :mod:`grasp.geometry.objects`).

Queries (docs/objects.md, "Meshes"), in the object frame, vectorised over points:

- **closest point / distance**: the exact closest point on the triangles: coal's bounding
  volume tree (OBBRSS, built once per mesh) finds the nearest triangle of each point, and the
  point and its barycentric coordinates on it are computed here (Ericson's regions). The
  backend was picked by measurement (docs/objects.md): a k-d tree of triangle centroids with
  an exactness bound was 2-5 times slower (its bound is loose a few mm off the surface).
- **sign**: the angle-weighted pseudo-normal of the closest feature (face, edge or vertex;
  Bærentzen & Aanæs 2005): ``(p − c)·N < 0`` inside. Exact for a closed, consistently
  wound mesh.
- **normal**: the normal at the closest point interpolated from the face's corner normals
  (each corner averages the faces around its vertex that meet the face at less than
  :data:`CREASE_ANGLE`), so a finely meshed curved surface has a normal that turns
  smoothly instead of jumping at each edge. Across a sharp edge (dihedral angle above the
  crease angle) the corner normals do not mix: on the surface or inside the normal is the
  face's own, as on a box; *outside*, a point whose closest point lies on a sharp edge or
  vertex gets ``(p − c)/‖p − c‖``, the distance's gradient, which turns continuously
  round the edge like the primitive box's.
- **ray exit**: the farthest crossing of the ray from the origin with the triangles
  (Möller–Trumbore); a ray that meets no triangle (the origin outside a non-convex solid,
  aimed past it) falls back on the closest point to ``origin + r_bound d̂``.
- **support**: ``max_v v·d̂`` over the vertices (exact: the hull's vertices are mesh vertices).
- **curvature**: the shape operator and principal curvatures at the closest point,
  estimated per face from its corner normals (:meth:`MeshObject.curvature_tensor`,
  :meth:`MeshObject.principal_curvatures`).
"""

from __future__ import annotations

import hashlib
import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp.errors import MeshError, MeshWarning, MissingDependencyError, ValidationError
from grasp.geometry.objects import GraspObject

FloatArray = NDArray[np.float64]

#: Faces meeting at a dihedral angle above this [rad] form a sharp edge (30°): their corner
#: normals are not averaged, and outside points whose closest point is on it take the
#: distance gradient as normal.
CREASE_ANGLE = math.radians(30.0)
#: A face whose area is below this fraction of the squared bounding size is degenerate.
DEGENERATE_AREA = 1e-14
#: Extents [m] outside which a mesh size is taken for a unit slip (see :data:`UNITS`).
SIZE_RANGE = (1e-3, 1.0)
#: Length units of mesh files and their size in metres.
UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
#: Barycentric coordinates below this count as zero (the point is on an edge or vertex).
_ON_EDGE = 1e-9
#: Queries of at most this many points take the Python-float path
#: (:meth:`_MeshQuery._closest_scalar`).
SCALAR_POINTS = 8


def _closest_on_triangles(
    p: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Closest points of triangles ``abc`` to ``p`` (all ``(..., 3)``) and their barycentrics.

    Ericson, *Real-Time Collision Detection*, §5.1.5, vectorised: the Voronoi region of the
    point (three vertices, three edges, the face) picks the formula.
    """
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.einsum("...i,...i", ab, ap)
    d2 = np.einsum("...i,...i", ac, ap)
    bp = p - b
    d3 = np.einsum("...i,...i", ab, bp)
    d4 = np.einsum("...i,...i", ac, bp)
    cp = p - c
    d5 = np.einsum("...i,...i", ab, cp)
    d6 = np.einsum("...i,...i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_face = vb / denom
        w_face = vc / denom
        v_ab = d1 / (d1 - d3)
        w_ac = d2 / (d2 - d6)
        w_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    shape = d1.shape
    u = np.empty(shape)
    v = np.empty(shape)
    w = np.empty(shape)
    # Regions, later ones first so the earlier (vertex) tests win where they overlap.
    regions = [
        (np.ones(shape, bool), (1.0 - v_face - w_face, v_face, w_face)),
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), (0.0, 1.0 - w_bc, w_bc)),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), (1.0 - w_ac, 0.0, w_ac)),
        ((d6 >= 0) & (d5 <= d6), (0.0, 0.0, 1.0)),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), (1.0 - v_ab, v_ab, 0.0)),
        ((d3 >= 0) & (d4 <= d3), (0.0, 1.0, 0.0)),
        ((d1 <= 0) & (d2 <= 0), (1.0, 0.0, 0.0)),
    ]
    for mask, (uu, vv, ww) in regions:
        u = np.where(mask, uu, u)
        v = np.where(mask, vv, v)
        w = np.where(mask, ww, w)
    bary = np.stack([u, v, w], axis=-1)
    point = bary[..., :1] * a + bary[..., 1:2] * b + bary[..., 2:] * c
    return point, bary


def _dot(x: list, y: list) -> float:
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


def _closest_on_triangle(p: list, a: list, b: list, c: list) -> list:
    """Barycentrics of the point of triangle ``abc`` closest to ``p`` (Python floats).

    :func:`_closest_on_triangles` for one point, in Ericson's order (vertex A, B, edge AB,
    vertex C, edge AC, edge BC, face), which gives the same region where tests overlap.
    """
    ab = [b[k] - a[k] for k in range(3)]
    ac = [c[k] - a[k] for k in range(3)]
    ap = [p[k] - a[k] for k in range(3)]
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    if d1 <= 0 and d2 <= 0:
        return [1.0, 0.0, 0.0]
    bp = [p[k] - b[k] for k in range(3)]
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    if d3 >= 0 and d4 <= d3:
        return [0.0, 1.0, 0.0]
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        v = d1 / (d1 - d3)
        return [1.0 - v, v, 0.0]
    cp = [p[k] - c[k] for k in range(3)]
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    if d6 >= 0 and d5 <= d6:
        return [0.0, 0.0, 1.0]
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        w = d2 / (d2 - d6)
        return [1.0 - w, 0.0, w]
    va = d3 * d6 - d5 * d4
    if va <= 0 and d4 - d3 >= 0 and d5 - d6 >= 0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return [0.0, 1.0 - w, w]
    denom = va + vb + vc
    v, w = vb / denom, vc / denom
    return [1.0 - v - w, v, w]


def _mass_integrals(v: FloatArray, f: FloatArray) -> tuple[float, FloatArray, FloatArray]:
    """Volume [m³], centroid [m] and second moment ``∫ x xᵀ dV`` about the origin [m⁵].

    Signed tetrahedra from the origin to each face: volume ``det(a, b, c)/6``, centroid
    ``(a + b + c)/4``, second moment ``V/20 (aaᵀ + bbᵀ + ccᵀ + ssᵀ)`` with ``s = a + b + c``.
    """
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    volume = float(vol.sum())
    s = a + b + c
    centroid = (vol[:, None] * s).sum(axis=0) / (4.0 * volume) if volume != 0 else np.zeros(3)
    outer = (
        np.einsum("i,ij,ik->jk", vol, a, a)
        + np.einsum("i,ij,ik->jk", vol, b, b)
        + np.einsum("i,ij,ik->jk", vol, c, c)
        + np.einsum("i,ij,ik->jk", vol, s, s)
    ) / 20.0
    return volume, centroid, outer


def _check_topology(f: FloatArray, path: Any) -> None:
    """Closed and consistently wound: each directed edge once, each edge in both directions."""
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    n_v = int(f.max()) + 1
    directed = np.unique(e[:, 0] * n_v + e[:, 1], return_counts=True)[1]
    lo, hi = np.minimum(e[:, 0], e[:, 1]), np.maximum(e[:, 0], e[:, 1])
    undirected = np.unique(lo * n_v + hi, return_counts=True)[1]
    if np.any(undirected != 2):
        open_edges = int(np.sum(undirected == 1))
        many = int(np.sum(undirected > 2))
        raise MeshError(
            "watertight",
            f"not a closed surface: {open_edges} edge(s) on one face only (holes) and {many} "
            f"on more than two, of {undirected.size}; pass repair=True to fill holes and fix "
            f"the winding (or take the convex hull, with a warning)",
            path=path,
        )
    twice = int(np.sum(directed > 1))
    if twice:
        raise MeshError(
            "winding",
            f"inconsistent winding: {twice} edge(s) run the same way in both faces that share "
            f"them; pass repair=True to make the winding consistent and outward",
            path=path,
        )


@dataclass(frozen=True, eq=False)
class MeshObject(GraspObject):
    """A uniform solid bounded by a closed triangle mesh.

    Build one from a file with :meth:`from_file`, or from arrays. The vertices are moved so
    that the origin is the centre of mass (:attr:`file_com` is the shift).

    Attributes:
        vertices: ``(V, 3)`` vertex coordinates in the object frame [m].
        faces: ``(F, 3)`` vertex indices, counter-clockwise seen from outside.
        mass: Mass [kg], ≥ 0 (default: 0).
        position: Centre of mass in the world [m].
        rpy: Orientation (roll, pitch, yaw) [rad].
        source: Where the mesh came from (a file path), for messages.

    Raises:
        MeshError: empty, not closed, wound inconsistently or inside out, or with degenerate
            faces (``.check`` says which).
    """

    vertices: Any
    faces: Any
    mass: float = 0.0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str | None = None
    file_com: FloatArray = field(init=False, repr=False)
    volume: float = field(init=False, repr=False)
    _second_moment: FloatArray = field(init=False, repr=False)
    _rotation: FloatArray = field(init=False, repr=False, compare=False)

    shape: ClassVar[str] = "mesh"

    def __post_init__(self) -> None:
        path = self.source
        v = np.asarray(self.vertices, dtype=float)
        f = np.asarray(self.faces)
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
            raise MeshError(
                "empty",
                f"no triangles (vertices of shape {v.shape}, faces of shape {f.shape}; "
                f"expected (V, 3) and (F, 3) with F ≥ 4)",
                path=path,
            )
        if not np.all(np.isfinite(v)):
            raise ValidationError("vertices", "non-finite values", "finite coordinates in m")
        if not np.issubdtype(f.dtype, np.integer) or f.min() < 0 or f.max() >= len(v):
            raise ValidationError("faces", f"indices in [{f.min()}, {f.max()}]", "ints < V")
        f = f.astype(np.int64)
        size = float(np.max(np.ptp(v, axis=0)))
        area = 0.5 * np.linalg.norm(
            np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1
        )
        bad = np.flatnonzero(area <= DEGENERATE_AREA * size * size)
        if bad.size:
            raise MeshError(
                "degenerate",
                f"{bad.size} face(s) of zero area (first: {bad[:5].tolist()}); pass "
                f"repair=True to remove them",
                path=path,
            )
        _check_topology(f, path)
        volume, com, outer = _mass_integrals(v, f)
        if volume <= 0.0:
            raise MeshError(
                "winding",
                f"inside out: the faces wind clockwise seen from outside (signed volume "
                f"{volume:.3g} m³); pass repair=True to flip them",
                path=path,
            )
        v = v - com
        second = outer - volume * np.outer(com, com)  # about the centre of mass
        for name, arr in (
            ("vertices", v),
            ("faces", f),
            ("file_com", com),
            ("_second_moment", second),
        ):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "volume", volume)
        self._init_pose()

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the query structures (coal's tree cannot be pickled; rebuilt)."""
        state = dict(self.__dict__)
        state.pop("_query", None)
        return state

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_file(
        cls,
        path: str | Path,
        *,
        mass: float | None = None,
        density: float | None = None,
        scale: float = 1.0,
        units: str = "m",
        repair: bool = False,
        position: ArrayLike = (0.0, 0.0, 0.0),
        rpy: ArrayLike = (0.0, 0.0, 0.0),
    ) -> MeshObject:
        """Load an OBJ, STL, PLY or GLB file (through trimesh, extra ``grasp[mesh]``).

        Args:
            path: The mesh file.
            mass: Mass [kg], ≥ 0 (as the primitives'); give this or ``density``, not both.
            density: Density [kg/m³]; the mass is ``density × volume``.
            scale: Factor on the coordinates after the unit (default 1).
            units: Length unit of the file's coordinates, one of :data:`UNITS`.
            repair: Fix what can be fixed, with a ``grasp.errors.MeshWarning`` for each
                change: merge vertices, drop degenerate and duplicate faces, make the winding
                consistent and outward, fill holes; if it is still open, use its convex hull.
            position: Centre of mass in the world [m].
            rpy: Orientation [rad].

        Raises:
            MeshError: the file is unreadable or empty, not closed, wound inside out or
                inconsistently, has degenerate faces (without ``repair``), or its size after
                the unit is outside :data:`SIZE_RANGE` (a unit slip: the message gives the
                size in the other units).
            ValidationError: both or neither of ``mass`` and ``density``; a bad unit or scale.
            MissingDependencyError: trimesh is not installed.
        """
        if (mass is None) == (density is None):
            raise ValidationError(
                "mass, density",
                (mass, density),
                "exactly one of mass [kg] and density [kg/m³]",
                detail="both given" if mass is not None else "neither given",
            )
        if units not in UNITS:
            raise ValidationError("units", units, f"one of {', '.join(UNITS)}")
        factor = UNITS[units] * check.positive("scale", scale)
        v, f = _read(Path(path), repair)
        v = v * factor
        _check_size(v, path, units, factor)
        if repair:
            v, f = _repair(v, f, path)
        obj = cls(v, f, 0.0, tuple(position), tuple(rpy), source=str(path))
        m = check.nonnegative("mass", mass, "kg") if mass is not None else None
        if m is None:
            m = check.positive("density", density, "kg/m³") * obj.volume
        object.__setattr__(obj, "mass", float(m))
        digest = hashlib.sha1(Path(path).read_bytes()).hexdigest()
        object.__setattr__(obj, "_file", (Path(path), factor, digest, repair))
        return obj

    # ------------------------------------------------------------------ physics
    @property
    def density(self) -> float:
        """Mass over volume [kg/m³]."""
        return self.mass / self.volume

    @property
    def inertia(self) -> FloatArray:
        """Inertia about the centre of mass, object frame [kg·m²]: ``ρ (tr(S) I − S)``."""
        s = self._second_moment * self.density
        return np.trace(s) * np.eye(3) - s

    @property
    def bounding_radius(self) -> float:
        """Largest vertex distance from the centre of mass [m]."""
        return float(np.max(np.linalg.norm(self.vertices, axis=1)))

    @property
    def is_convex(self) -> bool:
        """Whether the solid is convex: its hull's volume is the mesh's (to 1e-6)."""
        return self._convex

    @cached_property
    def _convex(self) -> bool:
        return _is_convex(self.vertices, self.volume)

    @cached_property
    def convex_pieces(self) -> tuple[tuple[FloatArray, FloatArray], ...]:
        """Convex pieces ``(vertices, faces)`` (object frame) whose union covers the solid.

        What link collisions (coal) and MuJoCo use. A convex mesh is its own piece. Otherwise
        the pieces are read from ``<file>.pieces.npz`` next to the mesh file when it matches
        the file's bytes, or computed with CoACD (``grasp[sim]``; seconds to a minute) and
        written there; without CoACD the convex hull stands in, with a
        ``grasp.errors.MeshWarning`` (it fills cavities: links cannot enter a mug's
        opening or handle). Each piece is a hull of part of the surface, so the union
        contains the solid (conservative for collisions).
        """
        if self.is_convex:
            return ((self.vertices, self.faces),)
        info = getattr(self, "_file", None)
        cache = _pieces_path(info[0]) if info else None
        if cache is not None:
            pieces = _read_pieces(cache, info)
            if pieces is not None:
                return tuple((v * info[1] - self.file_com, f) for v, f in pieces)
        try:
            import coacd
        except ImportError:
            warnings.warn(
                f"{self.source or 'mesh'}: CoACD is not installed (pip install 'grasp[sim]'); "
                f"its convex hull stands in for the non-convex mesh in collisions, which "
                f"fills its cavities",
                MeshWarning,
                stacklevel=2,
            )
            return (_hull(self.vertices),)
        coacd.set_log_level("error")
        parts = coacd.run_coacd(coacd.Mesh(self.vertices, self.faces), threshold=0.05)
        pieces = tuple(
            (np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)) for v, f in parts
        )
        if cache is not None:
            _write_pieces(cache, info, [((v + self.file_com) / info[1], f) for v, f in pieces])
        return pieces

    # ------------------------------------------------------------------ queries
    @cached_property
    def _query(self) -> _MeshQuery:
        return _MeshQuery(self.vertices, self.faces)

    def _signed_distance_local(self, p: FloatArray) -> FloatArray:
        return self._query.closest(p)["sd"]

    def _closest_point_local(self, p: FloatArray) -> FloatArray:
        return self._query.closest(p)["point"]

    def _face_normal_local(self, p: FloatArray) -> FloatArray:
        return self._query.closest(p)["smooth"]

    def normal_at(self, p_world: ArrayLike) -> FloatArray:
        """Outward unit normal (world) at the surface point closest to each world point.

        The interpolated corner normal at the closest point (module docstring); outside, at a
        sharp edge or vertex, the distance gradient ``(p − c)/‖p − c‖``.
        """
        q = self._query.closest(self.to_object(p_world))
        return q["normal"] @ self.rotation.T

    def _ray_exit_local(self, d: FloatArray) -> FloatArray:
        return self._query.ray_exit(d, self.bounding_radius)

    def _support_local(self, d: FloatArray) -> FloatArray:
        return np.max(d @ self.vertices.T, axis=-1)

    def crease_distance(
        self, p_world: ArrayLike, *, project: bool = False
    ) -> tuple[Any, FloatArray]:
        """Distance [m] from each world point to the nearest sharp edge, and its gradient.

        A sharp edge (a crease) is an edge whose two faces meet at a dihedral angle above
        :data:`CREASE_ANGLE`: a box's edges, a cylinder's rims, a mug's lip; the flat-face
        patch and torsion models stop being true across one (:mod:`grasp.hands.edges`).
        The gradient is the unit vector from the nearest point of the nearest crease to the
        point, projected onto the tangent plane at the point's closest surface point (the
        direction along the surface away from the crease; world axes). ``inf`` and zeros
        on a mesh without creases. ``p_world`` (3,) gives a float and (3,); (..., 3)
        points give arrays (...) and (..., 3).

        ``project``: measure from each point's closest surface point instead (what
        :func:`grasp.hands.edges.edge_depth` asks of a tip centre): one closest-point
        query gives that point and the normal of its tangent plane.
        """
        pts = np.asarray(p_world, dtype=float)
        shape = pts.shape[:-1]
        local = np.asarray(self.to_object(pts), dtype=float).reshape(-1, 3)
        seg = self._query.creases
        if len(seg) == 0:
            d, g = np.full(len(local), np.inf), np.zeros((len(local), 3))
        else:
            q = self._query.closest(local)
            if project:
                local = q["point"].reshape(-1, 3)
            a, ab = seg[:, 0], seg[:, 1] - seg[:, 0]  # (E, 3)
            t = np.einsum("nei,ei->ne", local[:, None, :] - a[None], ab) / np.einsum(
                "ei,ei->e", ab, ab
            )
            near = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]  # (n, E, 3)
            dist = np.linalg.norm(local[:, None, :] - near, axis=2)
            k = np.argmin(dist, axis=1)
            rows = np.arange(len(local))
            d = dist[rows, k]
            away = local - near[rows, k]
            n = q["smooth"].reshape(-1, 3)  # the tangent plane at the closest point
            away = away - np.einsum("ni,ni->n", away, n)[:, None] * n  # along the surface
            size = np.linalg.norm(away, axis=1, keepdims=True)
            g = np.where(size > 0.0, away / np.where(size > 0.0, size, 1.0), 0.0)
            g = g @ self.rotation.T
        if not shape:
            return float(d[0]), g[0]
        return d.reshape(shape), g.reshape(*shape, 3)

    def principal_curvatures(self, p_world: ArrayLike) -> FloatArray:
        """Principal curvatures ``(κ1, κ2)`` [1/m] (≥ 0 convex) at the closest surface point.

        Estimated per face from the corner normals (:func:`_face_curvatures`): the value of
        the face the closest point lies on; ``κ1 ≥ κ2``.
        """
        q = self._query.closest(self.to_object(p_world))
        return self._query.curvatures[q["face"]]

    def _curvature_local(self, p: FloatArray) -> FloatArray:
        """The shape operator of the face the closest point lies on (constant per face)."""
        return self._query.shape_operators[self._query.closest(p)["face"]]


class _MeshQuery:
    """Precomputed arrays of one mesh (object frame) for the queries."""

    def __init__(self, v: FloatArray, f: FloatArray) -> None:
        self.v, self.f = v, f
        tri = v[f]  # (F, 3, 3)
        self.tri = tri
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        self.face_n = cross / np.linalg.norm(cross, axis=1, keepdims=True)
        self.size = float(np.max(np.ptp(v, axis=0)))
        self._normals()
        self._last_key: Any = None
        self._last: dict[str, FloatArray] = {}

    def _normals(self) -> None:
        """Corner normals (crease-aware), pseudo-normals and sharp-feature flags."""
        v, f, n = self.v, self.f, self.face_n
        n_f, n_v = len(f), len(v)
        tri = self.tri
        # Interior angle at each corner.
        e1 = np.roll(tri, -1, axis=1) - tri
        e2 = np.roll(tri, 1, axis=1) - tri
        cosang = np.einsum("fki,fki->fk", e1, e2) / (
            np.linalg.norm(e1, axis=2) * np.linalg.norm(e2, axis=2)
        )
        angle = np.arccos(np.clip(cosang, -1.0, 1.0))  # (F, 3)
        # Vertex pseudo-normals: angle-weighted face normals.
        vn = np.zeros((n_v, 3))
        np.add.at(vn, f.ravel(), (angle[:, :, None] * n[:, None, :]).reshape(-1, 3))
        self.vertex_pn = vn / np.linalg.norm(vn, axis=1, keepdims=True)
        # Faces around each vertex, padded with -1.
        order = np.argsort(f.ravel(), kind="stable")
        verts = f.ravel()[order]
        faces_of = order // 3
        counts = np.bincount(verts, minlength=n_v)
        deg = int(counts.max())
        start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        slot = np.arange(len(verts)) - start[verts]
        ring = -np.ones((n_v, deg), dtype=np.int64)
        ring[verts, slot] = faces_of
        ring_angle = np.zeros((n_v, deg))
        ring_angle[verts, slot] = angle.ravel()[order]
        # Corner normals: faces around the corner's vertex within the crease angle of the face.
        cos_crease = math.cos(CREASE_ANGLE)
        around = ring[f]  # (F, 3, deg)
        w = ring_angle[f] * (around >= 0)
        dots = np.einsum("fi,fkdi->fkd", n, n[np.maximum(around, 0)])
        w = w * (dots >= cos_crease)
        cn = np.einsum("fkd,fkdi->fki", w, n[np.maximum(around, 0)])
        self.corner_n = cn / np.linalg.norm(cn, axis=2, keepdims=True)
        # Edges: edge k of a face is opposite corner k, from corner k+1 to corner k+2.
        a = f[:, [1, 2, 0]]
        b = f[:, [2, 0, 1]]
        key = np.minimum(a, b) * n_v + np.maximum(a, b)  # (F, 3)
        flat = key.ravel()
        sort = np.argsort(flat, kind="stable")
        # Closed mesh: every undirected edge is on exactly two faces, adjacent after sorting.
        first, second = sort[0::2], sort[1::2]
        other = np.empty(len(flat), dtype=np.int64)
        other[first], other[second] = second // 3, first // 3
        other = other.reshape(n_f, 3)
        self.edge_pn = n[:, None, :] + n[other]  # (F, 3, 3), unnormalised is enough for a sign
        self.sharp_edge = np.einsum("fi,fki->fk", n, n[other]) < cos_crease
        sharp_v = np.zeros(n_v, bool)
        sharp_v[a[self.sharp_edge]] = True
        sharp_v[b[self.sharp_edge]] = True
        self.sharp_vertex = sharp_v
        self.ring = ring
        # each sharp edge once (on the face of lower index), as a segment (E, 2, 3)
        once = self.sharp_edge & (np.arange(n_f)[:, None] < other)
        self.creases = np.stack([v[a[once]], v[b[once]]], axis=1)

    def closest(self, p: FloatArray) -> dict[str, FloatArray]:
        """Closest point, face, barycentrics, signed distance and normals for points ``p``.

        The last answer is kept: contact kinematics asks for the distance, the closest point
        and the normal of the same point in turn.
        """
        key = (p.shape, p.tobytes())
        if key == self._last_key:
            return self._last
        out = self._closest(p)
        self._last_key, self._last = key, out
        return out

    def _closest(self, p: FloatArray) -> dict[str, FloatArray]:
        shape = p.shape[:-1]
        pts = p.reshape(-1, 3)
        face = self._bvh_faces(pts)
        if len(pts) <= SCALAR_POINTS:
            return self._closest_scalar(pts, face, shape)
        tri = self.tri[face]
        point, bc = _closest_on_triangles(pts, tri[:, 0], tri[:, 1], tri[:, 2])
        best = np.linalg.norm(point - pts, axis=1)
        sd, smooth, normal = self._sign_and_normals(pts, point, face, bc, best)
        return {
            "sd": sd.reshape(shape),
            "point": point.reshape(shape + (3,)),
            "face": face.reshape(shape),
            "bary": bc.reshape(shape + (3,)),
            "smooth": smooth.reshape(shape + (3,)),
            "normal": normal.reshape(shape + (3,)),
        }

    def _closest_scalar(self, pts: FloatArray, face: FloatArray, shape: tuple) -> dict:
        """:meth:`_closest` for a few points, in Python floats.

        numpy's per-call cost is most of a one-point query (150-250 us of CPU against
        20-40 us here, loaded 2-core box); the formulas are those of the batch path.
        """
        n = len(pts)
        sd = np.empty(n)
        point = np.empty((n, 3))
        bary = np.empty((n, 3))
        smooth = np.empty((n, 3))
        normal = np.empty((n, 3))
        tol = 1e-12 * max(self.size, 1.0)
        for i in range(n):
            f = int(face[i])
            p = pts[i].tolist()
            a, b, c = self.tri[f].tolist()
            bc = _closest_on_triangle(p, a, b, c)
            q = [bc[0] * a[k] + bc[1] * b[k] + bc[2] * c[k] for k in range(3)]
            zero = [x < _ON_EDGE for x in bc]
            n_zero = sum(zero)
            if n_zero == 0:
                pn, sharp = self.face_n[f].tolist(), False
            elif n_zero == 1:
                kk = zero.index(True)
                pn, sharp = self.edge_pn[f, kk].tolist(), bool(self.sharp_edge[f, kk])
            else:
                vk = int(self.f[f, bc.index(max(bc))])
                pn, sharp = self.vertex_pn[vk].tolist(), bool(self.sharp_vertex[vk])
            diff = [p[k] - q[k] for k in range(3)]
            dist = math.sqrt(diff[0] ** 2 + diff[1] ** 2 + diff[2] ** 2)
            side = diff[0] * pn[0] + diff[1] * pn[1] + diff[2] * pn[2]
            d = -dist if side < 0.0 else dist
            d = 0.0 if dist <= tol else d
            cn = self.corner_n[f].tolist()
            sm = [bc[0] * cn[0][k] + bc[1] * cn[1][k] + bc[2] * cn[2][k] for k in range(3)]
            norm = math.sqrt(sm[0] ** 2 + sm[1] ** 2 + sm[2] ** 2)
            sm = [x / norm for x in sm]
            if sharp and d > tol:
                nn = [x / dist for x in diff]
            else:
                nn = sm
            sd[i], point[i], bary[i], smooth[i], normal[i] = d, q, bc, sm, nn
        return {
            "sd": sd.reshape(shape),
            "point": point.reshape(shape + (3,)),
            "face": np.asarray(face).reshape(shape),
            "bary": bary.reshape(shape + (3,)),
            "smooth": smooth.reshape(shape + (3,)),
            "normal": normal.reshape(shape + (3,)),
        }

    @cached_property
    def _bvh(self) -> tuple[Any, Any, Any, Any, Any]:
        """The OBBRSS tree (coal) of the triangles, with a point (a sphere of radius 1e-12 m)."""
        import coal

        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(self.f), len(self.v))
        bvh.addVertices(np.asarray(self.v, dtype=float))
        bvh.addTriangles(np.asarray(self.f, dtype=np.int64))
        bvh.endModel()
        point = coal.Sphere(1e-12)  # kept alive with the functor, which holds a pointer to it
        distance = coal.ComputeDistance(bvh, point)
        return (
            distance,
            coal.Transform3s(),
            coal.Transform3s(),
            coal.DistanceRequest(),
            (bvh, point),
        )

    def _bvh_faces(self, pts: FloatArray) -> FloatArray:
        """The triangle nearest each point, from coal's BVH distance query (exact)."""
        distance, tf, identity, request, _ = self._bvh
        import coal

        out = np.empty(len(pts), dtype=np.int64)
        result = coal.DistanceResult()
        for i, p in enumerate(pts):
            tf.setTranslation(p)
            result.clear()
            distance(identity, tf, request, result)
            out[i] = result.b1
        return out

    def _sign_and_normals(
        self, pts: FloatArray, point: FloatArray, face: FloatArray, bc: FloatArray, dist
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        zero = bc < _ON_EDGE
        n_zero = zero.sum(axis=1)
        # The feature the closest point is on: its pseudo-normal and whether it is sharp.
        pn = self.face_n[face].copy()
        sharp = np.zeros(len(pts), bool)
        on_edge = np.flatnonzero(n_zero == 1)
        if on_edge.size:
            kk = np.argmax(zero[on_edge], axis=1)
            pn[on_edge] = self.edge_pn[face[on_edge], kk]
            sharp[on_edge] = self.sharp_edge[face[on_edge], kk]
        on_vertex = np.flatnonzero(n_zero >= 2)
        if on_vertex.size:
            vk = self.f[face[on_vertex], np.argmax(bc[on_vertex], axis=1)]
            pn[on_vertex] = self.vertex_pn[vk]
            sharp[on_vertex] = self.sharp_vertex[vk]
        diff = pts - point
        side = np.einsum("ij,ij->i", diff, pn)
        tol = 1e-12 * max(self.size, 1.0)
        sd = np.where(side < 0.0, -dist, dist)
        sd = np.where(dist <= tol, 0.0, sd)
        smooth = np.einsum("ik,ikj->ij", bc, self.corner_n[face])
        smooth /= np.linalg.norm(smooth, axis=1, keepdims=True)
        grad = diff / np.where(dist > 0, dist, 1.0)[:, None]
        use_grad = sharp & (sd > tol)
        normal = np.where(use_grad[:, None], grad, smooth)
        return sd, smooth, normal

    def ray_exit(self, d: FloatArray, r_bound: float) -> FloatArray:
        """Farthest crossing ``t`` [m] of the rays ``t d`` (unit ``d``, ``(..., 3)``)."""
        shape = d.shape[:-1]
        dirs = d.reshape(-1, 3)
        a, e1 = self.tri[:, 0], self.tri[:, 1] - self.tri[:, 0]
        e2 = self.tri[:, 2] - self.tri[:, 0]
        out = np.empty(len(dirs))
        chunk = max(1, 500_000 // len(self.f))
        for s in range(0, len(dirs), chunk):
            dd = dirs[s : s + chunk]
            h = np.cross(dd[:, None, :], e2[None])  # (n, F, 3)
            det = np.einsum("fi,nfi->nf", e1, h)
            with np.errstate(divide="ignore", invalid="ignore"):
                inv = 1.0 / det
                sv = -a[None]
                u = np.einsum("nfi,nfi->nf", sv, h) * inv
                qv = np.cross(sv, e1[None])
                v = np.einsum("ni,nfi->nf", dd, qv) * inv
                t = np.einsum("fi,nfi->nf", e2, qv) * inv
                hit = (np.abs(det) > 1e-300) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
            out[s : s + chunk] = np.max(np.where(hit, t, -np.inf), axis=1)
        missed = ~np.isfinite(out)
        if np.any(missed):
            far = dirs[missed] * r_bound
            c = self.closest(far)["point"]
            out[missed] = np.einsum("ij,ij->i", c, dirs[missed])
        return out.reshape(shape)

    @cached_property
    def curvatures(self) -> FloatArray:
        """Per-face principal curvatures ``(κ1, κ2)`` [1/m] (:func:`_face_curvatures`)."""
        return _face_curvatures(self)[0]

    @cached_property
    def shape_operators(self) -> FloatArray:
        """Per-face shape operators ``(F, 3, 3)`` [1/m], object frame (:func:`_face_curvatures`)."""
        return _face_curvatures(self)[1]


def _is_convex(v: FloatArray, volume: float) -> bool:
    """Convex when the convex hull holds no more volume than the mesh (1e-6 relative)."""
    from scipy.spatial import ConvexHull

    return bool(ConvexHull(v).volume <= volume * (1.0 + 1e-6))


def _face_curvatures(q: _MeshQuery) -> tuple[FloatArray, FloatArray]:
    """Principal curvatures ``(κ1, κ2)`` and shape operators [1/m] of each face.

    From the face's corner normals.

    Rusinkiewicz's per-face estimate (2004): in the face's tangent basis the shape operator
    ``S`` (2×2, symmetric) is the least-squares fit of ``S e = Δn`` over the three edges
    ``e`` and the differences ``Δn`` of the corner normals at their ends. The corner
    normals do not mix across a sharp edge, so a box's faces and a cylinder's caps read 0,
    and a cylinder's side ``(1/r, 0)``. Eigenvalues ``κ1 ≥ κ2``, > 0 where convex; the
    operator in 3D is ``T S Tᵀ`` with ``T = [t1 t2]`` the face's tangent basis.
    """
    tri, n, cn = q.tri, q.face_n, q.corner_n
    t1 = tri[:, 1] - tri[:, 0]
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    nxt = [1, 2, 0]
    e = tri[:, nxt] - tri  # (F, 3 edges, 3)
    dn = cn[:, nxt] - cn
    ex, ey = np.einsum("fki,fi->fk", e, t1), np.einsum("fki,fi->fk", e, t2)
    nx, ny = np.einsum("fki,fi->fk", dn, t1), np.einsum("fki,fi->fk", dn, t2)
    zero = np.zeros_like(ex)
    # Unknowns (a, b, c) of S = [[a, b], [b, c]]: rows S e = (nx, ny) for each edge.
    rows = np.concatenate([np.stack([ex, ey, zero], -1), np.stack([zero, ex, ey], -1)], axis=1)
    rhs = np.concatenate([nx, ny], axis=1)  # (F, 6)
    ata = np.einsum("fki,fkj->fij", rows, rows)
    atb = np.einsum("fki,fk->fi", rows, rhs)
    sol = np.linalg.solve(ata, atb[..., None])[..., 0]
    a, b, c = sol[:, 0], sol[:, 1], sol[:, 2]
    mean = 0.5 * (a + c)
    rad = np.sqrt(0.25 * (a - c) ** 2 + b * b)
    s3 = (
        a[:, None, None] * t1[:, :, None] * t1[:, None, :]
        + b[:, None, None] * (t1[:, :, None] * t2[:, None, :] + t2[:, :, None] * t1[:, None, :])
        + c[:, None, None] * t2[:, :, None] * t2[:, None, :]
    )
    return np.stack([mean + rad, mean - rad], axis=1), s3


def _pieces_path(path: Path) -> Path:
    return path.with_name(path.name + ".pieces.npz")


def _read_pieces(cache: Path, info: tuple) -> list[tuple[FloatArray, FloatArray]] | None:
    """Pieces (file coordinates) of a cache that matches the mesh file, else None."""
    if not cache.is_file():
        return None
    try:
        with np.load(cache) as z:
            if str(z["sha1"]) != info[2] or bool(z["repair"]) != info[3]:
                return None
            return [(z[f"v{i}"], z[f"f{i}"]) for i in range(int(z["n"]))]
    except (OSError, KeyError, ValueError):
        return None


def _write_pieces(cache: Path, info: tuple, pieces: list) -> None:
    """Save pieces next to the mesh; a read-only folder just means no cache."""
    arrays: dict[str, Any] = {"sha1": info[2], "repair": info[3], "n": len(pieces)}
    for i, (v, f) in enumerate(pieces):
        arrays[f"v{i}"], arrays[f"f{i}"] = v, f
    try:
        np.savez_compressed(cache, **arrays)
    except OSError:
        pass


def _hull(v: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Convex hull ``(vertices, faces)``, outward-wound (scipy's Qhull)."""
    from scipy.spatial import ConvexHull

    h = ConvexHull(v)
    f = h.simplices.copy()
    pts = v[h.vertices]
    centre = pts.mean(axis=0)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    flip = np.einsum("ij,ij->i", n, v[f[:, 0]] - centre) < 0
    f[flip] = f[flip][:, ::-1]
    used, inverse = np.unique(f, return_inverse=True)
    return v[used], inverse.reshape(f.shape).astype(np.int64)


def _trimesh() -> Any:
    try:
        import trimesh
    except ImportError:  # pragma: no cover - the test extra installs it
        raise MissingDependencyError("loading a mesh file", "trimesh", "mesh") from None
    return trimesh


def _read(path: Path, repair: bool) -> tuple[FloatArray, FloatArray]:
    """Vertices and faces of a mesh file (every part of a GLB scene, concatenated)."""
    trimesh = _trimesh()
    if not path.is_file():
        raise MeshError("unreadable", "no such file", path=path)
    if path.stat().st_size == 0:
        raise MeshError("empty", "the file is empty (0 bytes)", path=path)
    try:
        mesh = trimesh.load(str(path), force="mesh", process=True, validate=False)
    except Exception as exn:  # trimesh raises many kinds on a broken file
        raise MeshError(
            "unreadable", f"trimesh cannot read it as OBJ/STL/PLY/GLB ({exn})", path=path
        ) from None
    faces = getattr(mesh, "faces", None)
    if faces is None or len(faces) == 0:
        raise MeshError("empty", "the file holds no triangles", path=path)
    return np.asarray(mesh.vertices, dtype=float), np.asarray(faces, dtype=np.int64)


def _check_size(v: FloatArray, path: Any, units: str, factor: float) -> None:
    extent = float(np.max(np.ptp(v, axis=0)))
    lo, hi = SIZE_RANGE
    if lo <= extent <= hi:
        return
    raw = extent / factor
    fits = [
        f"units={u!r} would make it {raw * s:g} m"
        for u, s in UNITS.items()
        if u != units and lo <= raw * s <= hi
    ]
    hint = "; " + ", ".join(fits) if fits else ""
    raise MeshError(
        "units",
        f"its largest extent is {extent:g} m with units={units!r}, outside "
        f"[{lo:g}, {hi:g}] m for an object held by a hand{hint} (or set scale)",
        path=path,
    )


def _repair(v: FloatArray, f: FloatArray, path: Any) -> tuple[FloatArray, FloatArray]:
    """Repair with trimesh, each change reported as a :class:`MeshWarning`."""
    trimesh = _trimesh()
    mesh = trimesh.Trimesh(v, f, process=True)
    done = []
    n0 = len(mesh.faces)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) < n0:
        done.append(f"removed {n0 - len(mesh.faces)} degenerate or duplicate face(s)")
    if not mesh.is_watertight:
        before = len(mesh.faces)
        trimesh.repair.fill_holes(mesh)
        if len(mesh.faces) > before:
            done.append(f"filled holes with {len(mesh.faces) - before} face(s)")
    winding_before = mesh.faces.copy()
    trimesh.repair.fix_normals(mesh)
    if winding_before.shape != mesh.faces.shape or np.any(winding_before != mesh.faces):
        done.append("made the winding consistent and outward")
    if not mesh.is_watertight or len(mesh.faces) < 4:
        mesh = mesh.convex_hull
        done.append(
            f"still not closed: replaced by its convex hull ({len(mesh.faces)} faces), which "
            f"fills any cavity"
        )
    if done:
        warnings.warn(f"{path}: repaired mesh: " + "; ".join(done), MeshWarning, stacklevel=3)
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)
