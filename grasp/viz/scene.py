"""A renderer-independent description of a grasp, drawn by :mod:`grasp.viz.html` and figure.

A :class:`Scene` holds, in the **world** frame and SI units:

- the object (a :class:`~grasp.geometry.objects.GraspObject`: shape, size, pose);
- one :class:`ContactView` per contact: point, contact frame (columns x, y, z in world,
  z the inward normal, theory §1), the force the finger puts on the object [N], the
  friction utilisation in [0, 1] and the contact patch (disk of radius ``a``, or rectangle
  ``2a × 2b`` with ``a`` across along contact x and ``b`` along the hemicylinder's axis y);
- optionally the external load on the object, the hand's link meshes (:class:`MeshView`:
  file, 4×4 world transform, scale, the model frame carrying it) and the fingertips mounted
  on the hand (:class:`TipView`: hemisphere or hemicylinder, radius, length, 4×4 world
  transform), which replace the link meshes on their tip frames (:attr:`Scene.visible_meshes`).

Each contact with a torsion ``m_z`` gets a :class:`TorsionGlyph` (:meth:`Scene.torsion_glyphs`):
a curved arrow about the contact normal whose sweep is ``TORSION_FULL_SWEEP · |m_z|/m_max``.

Build one from the ``grasp solve --json`` dictionary with :func:`scene_from_dict`, the hand
meshes from a Pinocchio model with :func:`hand_meshes` and the fingertips from a
:class:`~grasp.hands.hand.Hand` with :func:`hand_tip_views`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp.errors import ValidationError
from grasp.geometry import GraspObject, contact_frame, object_from_dict, rpy_to_matrix

FloatArray = NDArray[np.float64]

#: Below these, a tangential force [N] or a torsion [N·m] counts as zero when the matching
#: limit is zero (a point contact has no torsion limit; a contact with f_z = 0 no friction).
FORCE_EPS_N = 1e-9
MOMENT_EPS_NM = 1e-12

#: Mesh formats the renderers load (the figure draws STL and OBJ, the HTML page also DAE).
HAND_MESH_SUFFIXES = (".stl", ".obj", ".dae")

#: Default viewing direction (from the scene's centre towards the viewer), world.
DEFAULT_VIEW = (1.0, 0.65, 0.45)

#: The longest force arrow is about this fraction of the object's bounding radius.
ARROW_FRACTION = 0.8

#: With a hand, the longest arrow is up to this fraction of the hand's reach (the largest
#: distance from the object's centre to a link frame), so arrows read at the hand's scale.
HAND_ARROW_FRACTION = 0.5

#: Radius of the external-moment glyph, as a fraction of the object's bounding radius.
MOMENT_RADIUS_FRACTION = 0.55

#: Sweep of a torsion glyph at ``|m_z| = m_max`` [rad]: three quarters of a turn (270°).
TORSION_FULL_SWEEP = 1.5 * math.pi

#: Radius of every torsion glyph, as a fraction of the object's bounding radius.
TORSION_RADIUS_FRACTION = 0.2

#: Depth of a torsion glyph's plane below the contact point, into the object, as a fraction
#: of its radius (the glyph rings the force arrow's shaft).
TORSION_DEPTH_FRACTION = 0.3

#: Fingertip shapes a :class:`TipView` draws.
TIP_SHAPES = ("hemisphere", "hemicylinder")


def _rotation(name: str, value: Any, tol: float = 1e-6) -> FloatArray:
    try:
        R = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValidationError(name, value, "a 3x3 rotation matrix") from None
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValidationError(name, value, "a finite 3x3 rotation matrix")
    if not np.allclose(R.T @ R, np.eye(3), atol=tol) or np.linalg.det(R) <= 0.0:
        raise ValidationError(name, R.tolist(), f"an orthonormal matrix with det +1 (to {tol:g})")
    return R


def _optional_length(name: str, value: Any) -> float | None:
    if value is None:
        return None
    return check.nonnegative(name, value, "m")


def _frozen(arr: FloatArray) -> FloatArray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


def utilisation(
    wrench_local: ArrayLike, friction: float, torsion_limit: float | None = None
) -> float:
    """How close a contact is to its limit: ``√((‖f_t‖/(μ f_z))² + (m_z/m_max)²)`` in [0, 1].

    This is the ellipsoidal limit surface of theory §4 (the solver's ``utilisation``,
    ``‖(f_t, m_z/e)‖/(μ f_z)`` with ``e = m_max/(μ f_z)``), clipped to [0, 1].

    Args:
        wrench_local: ``(f_x, f_y, f_z, m_x, m_y, m_z)`` in the contact frame [N, N·m]
            (z the inward normal, so ``f_z ≥ 0`` pushes).
        friction: Coulomb coefficient μ > 0.
        torsion_limit: ``m_max`` at this normal force [N·m]; None (point contact) or 0 leaves
            out the torsion term unless ``|m_z|`` exceeds :data:`MOMENT_EPS_NM`.

    Returns:
        0 for a contact far from sliding, 1 at (or beyond) the friction or torsion limit. A
        tangential force with ``f_z ≤ 0`` counts as 1 (it cannot be carried).
    """
    w = check.vector("wrench_local", wrench_local, 6)
    mu = check.positive("friction", friction)
    f_t = math.hypot(w[0], w[1])
    cap = mu * w[2]
    if cap > 0.0:
        u_f = f_t / cap
    else:
        u_f = 0.0 if f_t <= FORCE_EPS_N else 1.0
    m_z = abs(w[5])
    m_max = 0.0 if torsion_limit is None else check.nonnegative("torsion_limit", torsion_limit)
    if m_max > 0.0:
        u_m = m_z / m_max
    else:
        u_m = 0.0 if m_z <= MOMENT_EPS_NM else 1.0
    return float(min(math.hypot(u_f, u_m), 1.0))


@dataclass(frozen=True)
class ContactView:
    """One contact as drawn.

    Attributes:
        name: Label (the finger's name for a hand).
        point_world: Contact point on the object's surface [m], world.
        frame_world: 3×3 contact frame in world (columns x, y, z; z = inward normal).
        force_world: Force of the finger on the object [N], world.
        moment_world: Moment of the finger on the object about the point [N·m], world.
        utilisation: Friction utilisation in [0, 1] (:func:`utilisation`).
        half_width: Patch half-width ``a`` [m] (disk radius for a hemisphere), None if no
            patch (point contact).
        half_length: Patch half-length ``b`` [m] along contact y for a hemicylinder, else None.
        torsion_limit: ``m_max`` [N·m] at this contact's normal force, None for a point
            contact (no torsion limit).
    """

    name: str
    point_world: FloatArray
    frame_world: FloatArray
    force_world: FloatArray
    moment_world: FloatArray = field(default_factory=lambda: np.zeros(3))
    utilisation: float = 0.0
    half_width: float | None = None
    half_length: float | None = None
    torsion_limit: float | None = None

    def __post_init__(self) -> None:
        pre = f"contact {self.name!r}"
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(
            self, "point_world", _frozen(check.vector(f"{pre} point_world", self.point_world, 3))
        )
        object.__setattr__(
            self, "frame_world", _frozen(_rotation(f"{pre} frame_world", self.frame_world))
        )
        object.__setattr__(
            self, "force_world", _frozen(check.vector(f"{pre} force_world", self.force_world, 3))
        )
        object.__setattr__(
            self,
            "moment_world",
            _frozen(check.vector(f"{pre} moment_world", self.moment_world, 3)),
        )
        object.__setattr__(
            self,
            "utilisation",
            check.in_range(f"{pre} utilisation", self.utilisation, 0.0, 1.0, "1 = at the limit"),
        )
        object.__setattr__(
            self, "half_width", _optional_length(f"{pre} half_width", self.half_width)
        )
        object.__setattr__(
            self, "half_length", _optional_length(f"{pre} half_length", self.half_length)
        )
        if self.torsion_limit is not None:
            object.__setattr__(
                self,
                "torsion_limit",
                check.nonnegative(f"{pre} torsion_limit", self.torsion_limit, "N*m"),
            )

    @property
    def torsion(self) -> float:
        """``m_z``: the moment about the inward normal (contact z) [N·m]."""
        return float(self.frame_world[:, 2] @ self.moment_world)

    @property
    def torsion_fraction(self) -> float:
        """``|m_z| / m_max`` clipped to [0, 1].

        0 when ``|m_z| ≤`` :data:`MOMENT_EPS_NM`; 1 for a torsion without a (positive) limit,
        which the contact cannot carry (as in :func:`utilisation`).
        """
        m = abs(self.torsion)
        if m <= MOMENT_EPS_NM:
            return 0.0
        if not self.torsion_limit:
            return 1.0
        return float(min(m / self.torsion_limit, 1.0))

    @property
    def patch_shape(self) -> str | None:
        """``"disk"``, ``"rectangle"`` (a half-length is given) or None (no patch, a = 0)."""
        if not self.half_width:
            return None
        return "disk" if self.half_length is None else "rectangle"

    @property
    def normal_world(self) -> FloatArray:
        """Inward unit normal (contact z) in world."""
        return self.frame_world[:, 2].copy()

    def patch_outline(self, n: int = 48) -> FloatArray:
        """Corners of the patch in the tangent plane, world [m].

        ``(n, 3)`` for a disk, ``(4, 3)`` for a rectangle (a along contact x, b along y),
        ``(0, 3)`` without a patch.
        """
        shape = self.patch_shape
        if shape is None:
            return np.zeros((0, 3))
        a = float(self.half_width)  # type: ignore[arg-type]
        if shape == "disk":
            t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
            local = np.stack([a * np.cos(t), a * np.sin(t)], axis=1)
        else:
            b = float(self.half_length)  # type: ignore[arg-type]
            local = np.array([[a, b], [-a, b], [-a, -b], [a, -b]])
        return self.point_world + local @ self.frame_world[:, :2].T


@dataclass(frozen=True)
class MeshView:
    """A mesh file placed in the world (a hand link).

    Attributes:
        path: The mesh file (STL, OBJ or DAE), existing.
        transform: 4×4 rigid transform mesh → world (rotation block orthonormal, det +1).
        scale: Per-axis scale applied in the mesh frame before ``transform`` (URDF ``scale``;
            turns the file's units into metres).
        name: Label (the geometry's name).
        rgba: Colour (0..1) from the model, or None for the default hand colour.
        frame: Name of the model frame the geometry is attached to ("" if unknown); a
            :class:`TipView` on that frame hides the mesh.
    """

    path: Path
    transform: FloatArray
    scale: FloatArray = field(default_factory=lambda: np.ones(3))
    name: str = ""
    rgba: tuple[float, float, float, float] | None = None
    frame: str = ""

    def __post_init__(self) -> None:
        p = Path(self.path)
        if not p.is_file():
            raise ValidationError(f"mesh {self.name!r} path", str(p), "an existing mesh file")
        if p.suffix.lower() not in HAND_MESH_SUFFIXES:
            raise ValidationError(
                f"mesh {self.name!r} path", str(p), f"a {', '.join(HAND_MESH_SUFFIXES)} file"
            )
        object.__setattr__(self, "path", p)
        object.__setattr__(self, "frame", str(self.frame))
        T = np.asarray(self.transform, dtype=float)
        if T.shape != (4, 4) or not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
            raise ValidationError(f"mesh {self.name!r} transform", T.tolist(), "a 4x4 transform")
        _rotation(f"mesh {self.name!r} transform rotation", T[:3, :3])
        check.vector(f"mesh {self.name!r} transform translation", T[:3, 3], 3)
        object.__setattr__(self, "transform", _frozen(T))
        s = check.vector(f"mesh {self.name!r} scale", np.broadcast_to(self.scale, 3), 3)
        if np.any(s <= 0.0):
            raise ValidationError(f"mesh {self.name!r} scale", s.tolist(), "scales > 0")
        object.__setattr__(self, "scale", _frozen(s))
        if self.rgba is not None:
            c = check.vector(f"mesh {self.name!r} rgba", self.rgba, 4)
            if np.any(c < 0.0) or np.any(c > 1.0):
                raise ValidationError(f"mesh {self.name!r} rgba", c.tolist(), "values in [0, 1]")
            object.__setattr__(self, "rgba", tuple(float(x) for x in c))

    @property
    def matrix(self) -> FloatArray:
        """``transform @ diag(scale, 1)``: mesh-file coordinates → world [m]."""
        return self.transform @ np.diag([*self.scale, 1.0])


def _rigid(name: str, value: Any) -> FloatArray:
    T = np.asarray(value, dtype=float)
    if T.shape != (4, 4) or not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValidationError(name, T.tolist(), "a 4x4 homogeneous transform")
    _rotation(f"{name} rotation", T[:3, :3])
    check.vector(f"{name} translation", T[:3, 3], 3)
    return _frozen(T)


@dataclass(frozen=True)
class TipView:
    """A fingertip mounted on a hand, as drawn: its real shape at its real pose.

    The tip's local frame (``transform``: local → world) has its origin at the tip centre
    (hemisphere: the sphere's centre; hemicylinder: the middle of its axis), z along the
    tip's ``pole`` (the pad: the drawn half is ``z ≥ 0``, its flat side at ``z = 0`` faces
    the finger) and, for a hemicylinder, y along its axis. The shape is
    :func:`grasp.viz.shapes.hemisphere_mesh` or :func:`~grasp.viz.shapes.hemicylinder_mesh`
    in that frame.

    Attributes:
        finger: Finger name.
        shape: ``"hemisphere"`` or ``"hemicylinder"``.
        radius: R [m].
        length: Hemicylinder length L [m]; None for a hemisphere.
        transform: 4×4 rigid transform tip frame → world.
        frame: Model frame of the finger's tip (distal) link: hand meshes attached to it
            (the URDF's own tip) are not drawn.
    """

    finger: str
    shape: str
    radius: float
    length: float | None
    transform: FloatArray
    frame: str = ""

    def __post_init__(self) -> None:
        pre = f"tip {self.finger!r}"
        object.__setattr__(self, "finger", str(self.finger))
        object.__setattr__(self, "frame", str(self.frame))
        if self.shape not in TIP_SHAPES:
            raise ValidationError(f"{pre} shape", self.shape, " or ".join(TIP_SHAPES))
        object.__setattr__(self, "radius", check.positive(f"{pre} radius", self.radius, "m"))
        if self.shape == "hemicylinder":
            object.__setattr__(self, "length", check.positive(f"{pre} length", self.length, "m"))
        elif self.length is not None:
            raise ValidationError(f"{pre} length", self.length, "None for a hemisphere")
        object.__setattr__(self, "transform", _rigid(f"{pre} transform", self.transform))

    @property
    def centre_world(self) -> FloatArray:
        """The tip centre in the world [m]."""
        return self.transform[:3, 3].copy()

    def mesh(self) -> Any:
        """The shape as a :class:`grasp.viz.shapes.TriMesh` in the tip's local frame."""
        from grasp.viz import shapes

        if self.shape == "hemisphere":
            return shapes.hemisphere_mesh(self.radius)
        return shapes.hemicylinder_mesh(self.radius, self.length)  # type: ignore[arg-type]

    def triangles_world(self) -> FloatArray:
        """The shape's triangles in the world, ``(m, 3, 3)`` [m]."""
        return self.mesh().triangles(self.transform)


@dataclass(frozen=True)
class TorsionGlyph:
    """The curved arrow that shows one contact's torsion ``m_z`` (about the inward normal).

    A circle of ``radius`` about ``centre`` in the plane of the contact frame's x and y
    (on the normal line, :data:`TORSION_DEPTH_FRACTION` × radius inside the object, so it
    rings the force arrow); the arrow starts on contact x and turns by ``sweep``:
    ``sign(m_z) · fraction · TORSION_FULL_SWEEP``, counter-clockwise about the inward
    normal z for ``m_z > 0`` (right-hand rule: the twist the finger puts on the object).

    Attributes:
        contact: Index of the contact in :attr:`Scene.contacts`.
        centre: Centre of the circle, world [m].
        frame: The contact frame (columns x, y, z in world).
        radius: Circle radius [m] (the same for every contact of a scene).
        fraction: ``|m_z| / m_max`` in (0, 1] (:attr:`ContactView.torsion_fraction`).
        sweep: Signed turning angle [rad].
    """

    contact: int
    centre: FloatArray
    frame: FloatArray
    radius: float
    fraction: float
    sweep: float

    def points(self, n: int | None = None) -> FloatArray:
        """``(n, 3)`` world points along the arc, from its start to its end."""
        n = n or max(int(abs(self.sweep) / (math.pi / 48)) + 2, 2)
        t = np.linspace(0.0, self.sweep, n)
        F = self.frame
        return self.centre + self.radius * (
            np.cos(t)[:, None] * F[:, 0] + np.sin(t)[:, None] * F[:, 1]
        )


def _nice_floor(x: float) -> float:
    """The largest of 1, 2, 5 × 10^k not above ``x`` > 0."""
    k = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**k <= x * (1.0 + 1e-12):
            return m * 10.0**k
    return 10.0 ** (k - 1) * 5.0  # pragma: no cover - unreachable


@dataclass(frozen=True)
class Scene:
    """Everything a grasp view shows (world frame, SI units).

    Attributes:
        obj: The grasped object.
        contacts: The contacts.
        meshes: Hand link meshes (empty without a hand).
        tips: Fingertips mounted on the hand (:class:`TipView`); each hides the meshes on
            its tip frame.
        load_force_world: External force on the object at its origin [N] (gravity plus the
            extra wrench's force), or None.
        title: A caption (status, objective).
        force_scale: Arrow length per newton [m/N]; None picks :attr:`arrow_scale`
            automatically.
        load_moment_world: External moment on the object about its origin [N·m], or None.
        load_case: Which load case is shown, e.g. ``"load case 1 of 3"`` (empty: say
            nothing).
    """

    obj: GraspObject
    contacts: tuple[ContactView, ...] = ()
    meshes: tuple[MeshView, ...] = ()
    load_force_world: FloatArray | None = None
    title: str = ""
    force_scale: float | None = None
    tips: tuple[TipView, ...] = ()
    load_moment_world: FloatArray | None = None
    load_case: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.obj, GraspObject):
            raise ValidationError("obj", self.obj, "a GraspObject (Sphere, Cylinder, Box)")
        contacts = tuple(self.contacts)
        for c in contacts:
            if not isinstance(c, ContactView):
                raise ValidationError("contacts", c, "ContactView records")
        object.__setattr__(self, "contacts", contacts)
        meshes = tuple(m if isinstance(m, MeshView) else MeshView(*m) for m in self.meshes)
        object.__setattr__(self, "meshes", meshes)
        tips = tuple(self.tips)
        for t in tips:
            if not isinstance(t, TipView):
                raise ValidationError("tips", t, "TipView records")
        object.__setattr__(self, "tips", tips)
        if self.load_force_world is not None:
            object.__setattr__(
                self,
                "load_force_world",
                _frozen(check.vector("load_force_world", self.load_force_world, 3)),
            )
        if self.force_scale is not None:
            object.__setattr__(
                self, "force_scale", check.positive("force_scale", self.force_scale, "m/N")
            )
        if self.load_moment_world is not None:
            object.__setattr__(
                self,
                "load_moment_world",
                _frozen(check.vector("load_moment_world", self.load_moment_world, 3)),
            )

    @property
    def visible_meshes(self) -> tuple[MeshView, ...]:
        """The hand meshes drawn: all but those on a frame that carries a :class:`TipView`."""
        hidden = {t.frame for t in self.tips if t.frame}
        return tuple(m for m in self.meshes if not (m.frame and m.frame in hidden))

    @property
    def torsion_radius(self) -> float:
        """Radius of the torsion glyphs [m]: :data:`TORSION_RADIUS_FRACTION` × object size."""
        return TORSION_RADIUS_FRACTION * self.obj.bounding_radius

    def torsion_glyphs(self) -> tuple[TorsionGlyph | None, ...]:
        """One :class:`TorsionGlyph` per contact, in contact order; None where ``m_z = 0``.

        The sweep is ``TORSION_FULL_SWEEP · |m_z|/m_max`` (clipped to the full sweep), signed
        like ``m_z``; ``|m_z| ≤`` :data:`MOMENT_EPS_NM` draws nothing.
        """
        r = self.torsion_radius
        out: list[TorsionGlyph | None] = []
        for i, c in enumerate(self.contacts):
            f = c.torsion_fraction
            if f <= 0.0:
                out.append(None)
                continue
            sign = 1.0 if c.torsion > 0.0 else -1.0
            centre = c.point_world + TORSION_DEPTH_FRACTION * r * c.normal_world
            out.append(TorsionGlyph(i, centre, c.frame_world, r, f, sign * f * TORSION_FULL_SWEEP))
        return tuple(out)

    @property
    def max_force(self) -> float:
        """Largest force magnitude drawn (contacts and load) [N]."""
        forces = [float(np.linalg.norm(c.force_world)) for c in self.contacts]
        if self.load_force_world is not None:
            forces.append(float(np.linalg.norm(self.load_force_world)))
        return max(forces, default=0.0)

    @property
    def arrow_scale(self) -> float:
        """Arrow length per newton [m/N].

        ``force_scale`` if given; otherwise the largest 1, 2 or 5 × 10^k m/N at which the
        largest force's arrow is at most :data:`ARROW_FRACTION` of the object's bounding
        radius.
        """
        if self.force_scale is not None:
            return self.force_scale
        f = self.max_force
        target = ARROW_FRACTION * self.obj.bounding_radius
        if self.meshes:  # with a hand: readable at the hand's scale, not only the object's
            target = max(target, HAND_ARROW_FRACTION * self.hand_reach)
        return _nice_floor(target / f) if f > 0.0 else _nice_floor(target)

    @property
    def hand_reach(self) -> float:
        """Largest distance from the object's origin to a hand link frame [m] (0: no hand)."""
        o = self.obj.origin_world
        return max(
            (float(np.linalg.norm(m.transform[:3, 3] - o)) for m in self.meshes), default=0.0
        )

    def moment_glyph(self) -> TorsionGlyph | None:
        """The external moment as a curved arrow about its axis at the object's origin.

        A 270° arc (the size is not to scale; :attr:`load_note` gives the value) of radius
        :data:`MOMENT_RADIUS_FRACTION` × the object's bounding radius, counter-clockwise
        about the moment vector (right-hand rule). None without a moment.
        """
        m = self.load_moment_world
        if m is None or float(np.linalg.norm(m)) <= MOMENT_EPS_NM:
            return None
        z = m / np.linalg.norm(m)
        # the contact frame about z turned half a turn (x = _perpendicular(z)): where the
        # arc has always started
        frame = contact_frame(z) * np.array([-1.0, -1.0, 1.0])
        r = MOMENT_RADIUS_FRACTION * self.obj.bounding_radius
        return TorsionGlyph(-1, self.obj.origin_world, frame, r, 1.0, TORSION_FULL_SWEEP)

    @property
    def load_note(self) -> str:
        """The load shown, in words: the load case, the external force and moment."""
        parts = [self.load_case] if self.load_case else []
        if self.load_force_world is not None:
            f = self.load_force_world
            parts.append(f"external force {np.linalg.norm(f):.3g} N {_components(f)}")
        if self.load_moment_world is not None and np.linalg.norm(self.load_moment_world) > 0:
            m = self.load_moment_world
            parts.append(f"moment {np.linalg.norm(m):.3g} N·m {_components(m)}")
        return ", ".join(parts)

    @property
    def scale_note(self) -> str:
        """The arrow scale in words, e.g. ``"force arrows: 5 mm/N (largest 3.81 N)"``."""
        s = self.arrow_scale
        text = f"{s * 1e3:g} mm/N" if s < 1.0 else f"{s:g} m/N"
        return f"force arrows: {text} (largest {self.max_force:.3g} N)"

    @property
    def most_utilised(self) -> ContactView | None:
        """The contact closest to its limit (None without contacts)."""
        return max(self.contacts, key=lambda c: c.utilisation, default=None)

    def view_direction(self) -> FloatArray:
        """Default direction from the scene's centre to the viewer (world, unit).

        :data:`DEFAULT_VIEW` without a hand. With a hand, from the object's side away from
        the links, so they do not hide the contacts: facing the plane of the contacts
        (slightly tilted) when there are three or more; then tilted towards the outside of
        the contact with the largest ``|m_z|/m_max`` if its torsion glyph would be seen
        (nearly) edge-on.
        """
        d = np.asarray(DEFAULT_VIEW, dtype=float)
        d = d / np.linalg.norm(d)
        if not self.meshes:
            return d
        hand = np.mean([m.transform[:3, 3] for m in self.meshes], axis=0)
        away = self.obj.origin_world - hand
        away = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-9 else d
        if len(self.contacts) >= 3:
            # Face the plane of the contacts, from the side away from the hand's links.
            pts = np.array([c.point_world for c in self.contacts])
            n = np.linalg.svd(pts - pts.mean(axis=0))[2][-1]
            n = n if np.dot(n, away) >= 0.0 else -n
            v = n + 0.3 * d
        else:
            v = 2.0 * away + d
        v = v / np.linalg.norm(v)
        # Do not look at the largest torsion glyph edge-on: tilt towards the finger's side
        # of its contact (the outward normal) when the view grazes its plane.
        top = max(self.contacts, key=lambda c: c.torsion_fraction, default=None)
        if top is not None and top.torsion_fraction > 0.0:
            out = -top.normal_world
            if abs(float(v @ out)) < 0.4:
                v = v + 0.8 * out
                v = v / np.linalg.norm(v)
        return v

    def arrow_segments(self) -> list[tuple[FloatArray, FloatArray]]:
        """(tail, tip) of each contact's force arrow [m, world], in contact order.

        An arrow starts at the contact point and points along the force on the object (into
        the translucent object for a pushing finger); its length is ``|f| · arrow_scale``.
        """
        s = self.arrow_scale
        return [(c.point_world, c.point_world + s * c.force_world) for c in self.contacts]

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """World axis-aligned box ``(lower, upper)`` [m] around everything drawn."""
        from grasp.viz.meshes import read_mesh

        o = self.obj.origin_world
        r = self.obj.bounding_radius
        pts = [o - r, o + r]
        for tail, tip in self.arrow_segments():
            pts += [tail, tip]
        if self.load_force_world is not None:
            pts.append(o + self.arrow_scale * self.load_force_world)
        glyph = self.moment_glyph()
        if glyph is not None:
            pts.extend(glyph.points(8))
        for c in self.contacts:
            pts.extend(c.patch_outline(8))
        for g in self.torsion_glyphs():
            if g is not None:
                pts.extend(g.points(8))
        for t in self.tips:
            pts.append(t.triangles_world().reshape(-1, 3))
        for m in self.visible_meshes:
            if m.path.suffix.lower() == ".dae":
                pts.append(m.transform[:3, 3])
                continue
            v = read_mesh(m.path).reshape(-1, 3)
            M = m.matrix
            w = v @ M[:3, :3].T + M[:3, 3]
            pts += [w.min(axis=0), w.max(axis=0)]
        arr = np.vstack(pts)
        return arr.min(axis=0), arr.max(axis=0)


def _components(v: FloatArray) -> str:
    """``"(0, 0, -0.981)"``: a world vector's components, 3 significant digits."""
    return "(" + ", ".join(f"{0.0 if abs(x) < 1e-12 else x:.3g}" for x in v) + ")"


# --------------------------------------------------------------------- from the JSON dict
def _given_or_computed(d: Mapping[str, Any], where: str, w, mu: float, m_max) -> float:
    """The solver's ``utilisation`` when the record has it, else :func:`utilisation`."""
    if d.get("utilisation") is None:
        return utilisation(w, mu, m_max)
    u = check.nonnegative(f"{where}.utilisation", d["utilisation"])
    return float(min(u, 1.0))


def _contact_from_dict(d: Any, i: int) -> ContactView:
    where = f"contacts[{i}]"
    if not isinstance(d, Mapping):
        raise ValidationError(where, d, "a contact record (mapping)")
    for key in ("point", "frame", "wrench_local", "friction"):
        if key not in d:
            raise ValidationError(f"{where}.{key}", None, "a value (key missing)")
    R = _rotation(f"{where}.frame", d["frame"])
    w = check.vector(f"{where}.wrench_local", d["wrench_local"], 6)
    mu = check.positive(f"{where}.friction", d["friction"])
    m_max = d.get("torsion_limit")
    m_max = None if m_max is None else check.nonnegative(f"{where}.torsion_limit", m_max, "N*m")
    return ContactView(
        name=str(d.get("name") or f"contact {i}"),
        point_world=check.vector(f"{where}.point", d["point"], 3),
        frame_world=R,
        force_world=R @ w[:3],
        moment_world=R @ w[3:],
        utilisation=_given_or_computed(d, where, w, mu, m_max),
        half_width=_optional_length(f"{where}.half_width", d.get("half_width")),
        half_length=_optional_length(f"{where}.half_length", d.get("half_length")),
        torsion_limit=m_max,
    )


def scene_from_dict(
    solution: Mapping[str, Any],
    obj: GraspObject | Mapping[str, Any],
    hand_meshes: Iterable[MeshView | tuple[Any, ...]] | None = None,
    *,
    title: str | None = None,
    force_scale: float | None = None,
    tips: Iterable[TipView] | None = None,
) -> Scene:
    """The scene of a solution given as the ``grasp solve --json`` dictionary (docs/formats.md).

    Reads each contact's ``point`` [m], ``frame`` (3×3, columns = contact axes in world),
    ``wrench_local`` ``(f, m)`` [N, N·m], ``friction`` μ, ``torsion_limit`` [N·m, may be
    null], ``half_width`` and ``half_length`` [m, may be null]; the world force is
    ``frame @ f`` and the utilisation :func:`utilisation`. The load is
    ``object.external_wrench`` (force and moment), if given: load case 1 of the
    ``load_cases`` (the JSON's first case).

    Args:
        solution: The dictionary (``Solution.to_dict()`` or parsed ``--json`` output).
        obj: The object, or its ``[object]`` table from the problem file.
        hand_meshes: Link meshes, :class:`MeshView` or ``(path, transform, scale)`` tuples
            (see :func:`hand_meshes`).
        title: Caption; default from ``status`` and ``objective``.
        force_scale: Arrow length per newton [m/N]; default automatic.
        tips: The hand's mounted fingertips (:func:`hand_tip_views`), drawn in place of the
            meshes on their tip frames.

    Raises:
        ValidationError: a value is missing or invalid; the message names the key.
    """
    if not isinstance(solution, Mapping):
        raise ValidationError("solution", type(solution).__name__, "a mapping (the --json dict)")
    if not isinstance(obj, GraspObject):
        obj = object_from_dict(obj)
    raw = solution.get("contacts") or []
    if not isinstance(raw, Sequence) or isinstance(raw, (str, bytes)):
        raise ValidationError("contacts", raw, "a list of contact records")
    contacts = tuple(_contact_from_dict(c, i) for i, c in enumerate(raw))
    load = moment = None
    obj_table = solution.get("object") or {}
    ext = obj_table.get("external_wrench") if isinstance(obj_table, Mapping) else None
    if ext is not None:
        wrench = check.vector("object.external_wrench", ext, 6)
        load, moment = wrench[:3], wrench[3:]
    cases = solution.get("load_cases")
    n_cases = len(cases) if isinstance(cases, Sequence) and cases else 1
    if title is None:
        parts = [f"status: {solution.get('status', '?')}"]
        if isinstance(solution.get("objective"), (int, float)):
            parts.append(f"objective {solution['objective']:.4g}")
        hand = solution.get("hand") or {}
        if isinstance(hand, Mapping) and hand.get("name"):
            parts.append(f"hand {hand['name']}")
        title = ", ".join(parts)
    return Scene(
        obj=obj,
        contacts=contacts,
        meshes=tuple(hand_meshes or ()),
        load_force_world=load,
        title=title,
        force_scale=force_scale,
        tips=tuple(tips or ()),
        load_moment_world=moment,
        load_case=f"load case 1 of {n_cases}" if ext is not None else "",
    )


# ------------------------------------------------------------------------- hand meshes
def pose_matrix(pose: Any) -> FloatArray:
    """A pose as a 4×4 rigid transform (base → world).

    Accepts None (identity), a ``pinocchio.SE3``, a 4×4 matrix, a mapping with ``position``
    [m] and ``rpy`` [rad], or a ``(position, rpy)`` pair; rpy as in
    :func:`grasp.geometry.rotations.rpy_to_matrix`.
    """
    T = np.eye(4)
    if pose is None:
        return T
    if hasattr(pose, "homogeneous"):
        return np.array(pose.homogeneous, dtype=float)
    if isinstance(pose, Mapping):
        T[:3, :3] = rpy_to_matrix(check.vector("base_pose.rpy", pose.get("rpy", (0, 0, 0)), 3))
        T[:3, 3] = check.vector("base_pose.position", pose.get("position", (0, 0, 0)), 3)
        return T
    if np.shape(pose) == (4, 4):
        M = np.asarray(pose, dtype=float)
        if not np.allclose(M[3], [0, 0, 0, 1]):
            raise ValidationError("base_pose", M.tolist(), "a 4x4 homogeneous transform")
        _rotation("base_pose rotation", M[:3, :3])
        return M.copy()
    if isinstance(pose, Sequence) and len(pose) == 2:
        T[:3, :3] = rpy_to_matrix(check.vector("base_pose[1] (rpy)", pose[1], 3))
        T[:3, 3] = check.vector("base_pose[0] (position)", pose[0], 3)
        return T
    raise ValidationError(
        "base_pose",
        pose,
        "None, pinocchio.SE3, a 4x4 matrix, {'position', 'rpy'} or (position, rpy)",
    )


def hand_meshes(
    model: Any, geom_model: Any, q: ArrayLike, base_pose: Any = None
) -> tuple[MeshView, ...]:
    """World-placed link meshes of a Pinocchio hand at configuration ``q``.

    Runs forward kinematics and ``pinocchio.updateGeometryPlacements`` and returns one
    :class:`MeshView` per geometry that has a mesh file (primitives without a file are
    left out): ``transform = base_pose · oMg``, ``scale = meshScale``, the model's colour and
    the name of the frame the geometry hangs on (``frame``).

    Args:
        model: ``pinocchio.Model``.
        geom_model: Its visual ``pinocchio.GeometryModel`` (from
            ``pinocchio.buildModelsFromUrdf(urdf, package_dirs, geometry_types=VISUAL)``).
        q: Configuration (``model.nq`` values, Pinocchio order) [rad or m].
        base_pose: Model root → world (see :func:`pose_matrix`); default identity.

    Raises:
        ValidationError: bad ``q`` or pose, or a mesh file named by the model is missing.
    """
    import pinocchio as pin

    qv = check.vector("q", q, int(model.nq))
    base = pose_matrix(base_pose)
    data = model.createData()
    gdata = pin.GeometryData(geom_model)
    pin.forwardKinematics(model, data, qv)
    pin.updateGeometryPlacements(model, data, geom_model, gdata)
    out = []
    for i, g in enumerate(geom_model.geometryObjects):
        mesh_path = str(g.meshPath or "")
        if Path(mesh_path).suffix.lower() not in HAND_MESH_SUFFIXES:
            continue
        color = np.asarray(g.meshColor, dtype=float).reshape(-1)
        rgba = tuple(float(c) for c in np.clip(color, 0.0, 1.0)) if color.size == 4 else None
        out.append(
            MeshView(
                path=Path(mesh_path),
                transform=base @ np.asarray(gdata.oMg[i].homogeneous, dtype=float),
                scale=np.asarray(g.meshScale, dtype=float),
                name=g.name,
                rgba=rgba,
                frame=str(model.frames[g.parentFrame].name),
            )
        )
    return tuple(out)


def hand_meshes_from_urdf(
    urdf: str | Path,
    q: ArrayLike,
    base_pose: Any = None,
    package_dirs: Sequence[str | Path] = (),
) -> tuple[MeshView, ...]:
    """:func:`hand_meshes` of a URDF file's visual geometry.

    ``package://`` URIs are resolved in ``package_dirs`` (for example-robot-data: its
    ``share`` directory).
    """
    import pinocchio as pin

    p = Path(urdf)
    if not p.is_file():
        raise ValidationError("urdf", str(p), "an existing URDF file")
    model, visual = pin.buildModelsFromUrdf(
        str(p), package_dirs=[str(d) for d in package_dirs], geometry_types=pin.GeometryType.VISUAL
    )
    return hand_meshes(model, visual, q, base_pose)


# --------------------------------------------------------------------- mounted fingertips
def _perpendicular(v: FloatArray) -> FloatArray:
    """Some unit vector perpendicular to the unit ``v``: ``-x`` of its contact frame.

    (:func:`grasp.geometry.contact_frame` without an axis: ``v × e / ‖v × e‖``, ``e`` the
    world axis least aligned with ``v``.)
    """
    return -contact_frame(v / np.linalg.norm(v))[:, 0]


def tip_local_frame(shape: str, axis: ArrayLike, pole: ArrayLike) -> FloatArray:
    """Rotation tip-shape frame → distal (tip) frame, columns ``(x, y, z)``.

    z is the pad direction: the ``pole`` itself for a hemisphere, the pole made
    perpendicular to the axis for a hemicylinder (the half that
    :func:`grasp.hands.kinematics.tip_contact` counts as the pad). y is the
    hemicylinder's ``axis`` (for a hemisphere: the axis made perpendicular to the pole, which
    only turns the drawn mesh about its symmetry axis); ``x = y × z``.
    """
    a = np.asarray(axis, dtype=float).reshape(3)
    p = np.asarray(pole, dtype=float).reshape(3)
    a = a / np.linalg.norm(a)
    p = p / np.linalg.norm(p)
    if shape == "hemicylinder":
        z = p - (p @ a) * a
        z = z / np.linalg.norm(z) if np.linalg.norm(z) > 1e-9 else _perpendicular(a)
        return contact_frame(z, a)  # y = the axis (already perpendicular to z)
    y = a - (a @ p) * p
    return contact_frame(p, a if np.linalg.norm(y) > 1e-9 else _perpendicular(p))


def hand_tip_views(
    hand: Any, q: ArrayLike, base_pose: Any = None, fingers: Iterable[str] | None = None
) -> tuple[TipView, ...]:
    """The fingertips of a :class:`~grasp.hands.hand.Hand` at ``q``, as drawn.

    Args:
        hand: The hand, with its fingertips mounted (:func:`grasp.hands.hand.mount`): the
            shape, radius R, length L, centre ``offset``, ``axis`` and ``pole`` of each.
        q: Configuration (``hand.nq`` values, Pinocchio order) [rad or m].
        base_pose: Hand base → world (anything :func:`grasp.hands.hand.as_pose` takes).
        fingers: The fingers to draw; default every finger with a mounted fingertip (a
            finger still carrying its registry default keeps the URDF's own tip mesh).

    Returns:
        One :class:`TipView` per finger: ``transform = base · oMf(tip frame) · [Rₗ | offset]``
        (:func:`tip_local_frame`), so its origin is ``hand.tip_centre_world(finger, base)``.
        Runs ``hand.forward(q)`` (the hand's scratch data).
    """
    from grasp.hands.hand import as_pose

    base = as_pose(base_pose)
    hand.forward(q)
    names = (
        [f for f in hand.fingers if hand.tip(f).fingertip is not None]
        if fingers is None
        else list(fingers)
    )
    out = []
    for f in names:
        tip = hand.tip(f)
        local = np.eye(4)
        local[:3, :3] = tip_local_frame(tip.shape, tip.axis, tip.pole)
        local[:3, 3] = tip.offset
        T = np.asarray(hand.tip_pose_world(f, base).homogeneous, dtype=float) @ local
        out.append(TipView(f, tip.shape, tip.radius, tip.length, T, frame=tip.frame))
    return tuple(out)
