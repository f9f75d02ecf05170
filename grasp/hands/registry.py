"""The hand registry: one frozen :class:`HandDescription` per hand, and a Pinocchio loader.

Like robot_descriptions.py, a hand is a record naming where its model comes from, and
:func:`load_model` turns it into a ``pinocchio.Model``. Two sources exist:

- ``"example-robot-data:<path>"``: a URDF shipped by the ``example-robot-data`` distribution
  (found through its installed files, never a fixed machine path; meshes resolved through
  ``package_dirs``);
- ``"urdf:<path>"``: any URDF file (a user's own hand, :func:`grasp.hands.custom.describe_urdf`),
  meshes resolved through the record's ``package_dirs``;
- ``"builtin:<name>"``: a model built in code by :mod:`grasp.hands.builtin`.

A record with ``root`` set cuts the hand out of a larger model: the subtree below that
frame (e.g. the Franka hand ``panda_hand`` at the end of the Panda arm) becomes a fixed-base
model whose base frame is ``root`` (:func:`grasp.hands.custom.subtree`).

Each hand also has a folder ``hands/<name>/`` at the repository root with a README giving the
source, the licence and the citation of its torque limits (MuJoCo Menagerie's rule); the
package ships those READMEs (:func:`repository_root`).
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache, lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Any
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from grasp.errors import UnknownNameError, ValidationError

#: Allegro Hand joints in Pinocchio order (depth-first over the URDF: index, thumb, middle, ring).
ALLEGRO_JOINTS = tuple(
    f"joint_{i}.0" for i in (0, 1, 2, 3, 12, 13, 14, 15, 4, 5, 6, 7, 8, 9, 10, 11)
)

#: Continuous joint torque of the Allegro Hand used as default limit [N·m].
ALLEGRO_TORQUE_LIMIT_NM = 0.7

ALLEGRO_TORQUE_SOURCE = (
    "Wonik Robotics, Allegro Hand User's Manual v4.0, 'Technical Specifications' "
    "(wiki.wonikrobotics.com/AllegroHandWiki); the commonly quoted joint torque is 0.70 N·m. "
    "The URDF's effort='15' is a simulation bound, not the hardware torque. "
    "See hands/allegro_right/README.md for the state of this citation."
)


@dataclass(frozen=True)
class TipDefault:
    """The fingertip a hand carries unless another one is mounted.

    Attributes:
        shape: ``"hemisphere"`` or ``"hemicylinder"``.
        radius: Tip radius R [m].
        length: Hemicylinder length L [m]; None for a hemisphere.
        offset: Centre of the tip (sphere centre, or middle of the cylinder's axis) in the
            distal (tip) frame [m].
        axis: Hemicylinder axis in the tip frame (unit); for a hemisphere, unused.
        pole: Outward direction of the hemi-shape's apex in the tip frame: contacts are on
            the half of the sphere/cylinder around it (the finger pad).
    """

    shape: str = "hemisphere"
    radius: float = 0.012
    length: float | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    pole: tuple[float, float, float] = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class HandDescription:
    """A hand in the registry.

    Attributes:
        name: Registry name, e.g. ``"allegro_right"``.
        source: Model locator, ``"example-robot-data:<relative path>"`` or ``"builtin:<name>"``.
        fingers: Finger names users type → fingertip (distal) frame names in the model.
        finger_joints: Finger name → the names of the joints that move it.
        joint_names: All actuated joints in Pinocchio order (the order of ``q`` and ``τ``).
        torque_limit_nm: Per-joint limit |τ_j| ≤ τ_max,j [N·m; N for prismatic joints].
        torque_limit_source: Where the limits come from.
        tip: Default fingertip geometry and mounting (:class:`TipDefault`).
        preshape: Default starting configuration for placement (Pinocchio order) [rad or m].
        palm_point: A point of the palm's plane in the base frame, at the height where
            objects are held [m].
        palm_normal: Outward palm normal in the base frame (where objects are held).
        hold_point: Where an object's centre goes in the base frame [m] regardless of its
            size, or None to put it in front of the palm (see ``default_base_pose``).
        opposing: Name of the finger that opposes the others (``"thumb"``), or None.
        licence: Licence of the model files.
        readme: README path relative to the repository root.
        package_dirs: Folders ``package://`` mesh URIs are resolved in (URDF hands; the
            example-robot-data share folder is always searched too).
        root: Frame of the URDF that is the hand's base frame; the model is cut to the
            subtree below it. None: the URDF's root link.
        replaces_tips: Links whose collision geometry the mounted tips replace (besides the
            tip frames' own geometry): a distal link whose mesh carries the fingertip.
        finger_tips: Finger name → its own default tip (:class:`TipDefault`), overriding
            ``tip`` for that finger (a URDF hand's tips measured on each link's geometry).
        mimic: Joint couplings ``(joint, mimicked joint, multiplier, offset)``: ``q_joint =
            multiplier · q_mimicked + offset`` (URDF ``<mimic>``). Placement keeps them and the
            torque limits apply to the actuated (not mimicking) joints
            (:meth:`coupling`). Empty: every joint is independent.
        excluded_pairs: Pairs of links whose collisions with each other are not checked,
            like an SRDF ``disable_collisions`` (links of the model that overlap at rest).
    """

    name: str
    source: str
    fingers: Mapping[str, str]
    finger_joints: Mapping[str, tuple[str, ...]]
    joint_names: tuple[str, ...]
    torque_limit_nm: tuple[float, ...]
    torque_limit_source: str
    tip: TipDefault = field(default_factory=TipDefault)
    preshape: tuple[float, ...] = ()
    palm_point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    palm_normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    hold_point: tuple[float, float, float] | None = None
    opposing: str | None = None
    licence: str = ""
    readme: str = ""
    package_dirs: tuple[str, ...] = ()
    root: str | None = None
    replaces_tips: tuple[str, ...] = ()
    finger_tips: Mapping[str, TipDefault] = field(default_factory=dict)
    mimic: tuple[tuple[str, str, float, float], ...] = ()
    excluded_pairs: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "fingers", MappingProxyType(dict(self.fingers)))
        object.__setattr__(self, "finger_tips", MappingProxyType(dict(self.finger_tips)))
        object.__setattr__(
            self, "mimic", tuple((str(a), str(b), float(m), float(o)) for a, b, m, o in self.mimic)
        )
        object.__setattr__(
            self,
            "excluded_pairs",
            tuple(tuple(sorted((str(a), str(b)))) for a, b in self.excluded_pairs),
        )
        unknown = [f for f in self.finger_tips if f not in self.fingers]
        if unknown:
            raise UnknownNameError(f"finger of hand {self.name!r}", unknown[0], self.fingers)
        for joint, source, _, _ in self.mimic:
            for j in (joint, source):
                if j not in self.joint_names:
                    raise UnknownNameError(f"joint of hand {self.name!r}", j, self.joint_names)
        if {j for j, *_ in self.mimic} & {s for _, s, *_ in self.mimic}:
            raise ValidationError(
                f"{self.name}.mimic", self.mimic, "couplings to joints that mimic no other joint"
            )
        object.__setattr__(self, "package_dirs", tuple(str(d) for d in self.package_dirs))
        object.__setattr__(self, "replaces_tips", tuple(self.replaces_tips))
        object.__setattr__(
            self,
            "finger_joints",
            MappingProxyType({k: tuple(v) for k, v in self.finger_joints.items()}),
        )
        n = len(self.joint_names)
        if len(self.torque_limit_nm) != n:
            raise ValidationError(
                f"{self.name}.torque_limit_nm",
                len(self.torque_limit_nm),
                f"{n} limits, one per joint",
            )
        if self.preshape and len(self.preshape) != n:
            raise ValidationError(f"{self.name}.preshape", len(self.preshape), f"{n} joint values")
        if any(t <= 0 for t in self.torque_limit_nm):
            raise ValidationError(
                f"{self.name}.torque_limit_nm", self.torque_limit_nm, "limits > 0"
            )
        if self.opposing is not None and self.opposing not in self.fingers:
            raise ValidationError(f"{self.name}.opposing", self.opposing, "one of the fingers")

    @property
    def nq(self) -> int:
        """Number of joints (all hands here have nq = nv)."""
        return len(self.joint_names)

    @property
    def actuated_joints(self) -> tuple[str, ...]:
        """The joints that mimic no other (all of them without couplings), Pinocchio order."""
        mimics = {j for j, *_ in self.mimic}
        return tuple(j for j in self.joint_names if j not in mimics)

    def coupling(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with ``q = A z + b`` for the actuated joints' values ``z``.

        ``A`` is nq × n_actuated (``A[j, k] = 1`` for actuated joint k, the multiplier for a
        joint mimicking it), ``b`` holds the offsets. By virtual work the actuators' torques
        are ``Aᵀ τ`` for joint torques τ (a rigid coupling carries the rest).
        """
        act = self.actuated_joints
        A = np.zeros((self.nq, len(act)))
        b = np.zeros(self.nq)
        for k, j in enumerate(act):
            A[self.joint_names.index(j), k] = 1.0
        for joint, source, mult, off in self.mimic:
            i = self.joint_names.index(joint)
            A[i, act.index(source)] = mult
            b[i] = off
        return A, b

    def tip_default(self, finger: str) -> TipDefault:
        """The default tip of ``finger``: its own (``finger_tips``) or the hand's ``tip``."""
        self.tip_frame(finger)
        return self.finger_tips.get(finger, self.tip)

    def tip_frame(self, finger: str) -> str:
        """The fingertip frame name of ``finger``; unknown fingers raise, listing the known."""
        if finger not in self.fingers:
            raise UnknownNameError(f"finger of hand {self.name!r}", finger, self.fingers)
        return self.fingers[finger]

    def torque_limits(self, override: float | Mapping[str, float] | None = None) -> np.ndarray:
        """Per-joint limits [N·m], or ``override``.

        ``override`` is one limit for every joint (> 0), or a table joint name → limit
        replacing those joints' limits (an unknown joint raises, listing the joints).
        """
        if override is None:
            return np.array(self.torque_limit_nm, dtype=float)
        if isinstance(override, Mapping):
            out = np.array(self.torque_limit_nm, dtype=float)
            for joint, v in override.items():
                if joint not in self.joint_names:
                    raise UnknownNameError(f"joint of hand {self.name!r}", joint, self.joint_names)
                x = float(v)
                if not np.isfinite(x) or x <= 0.0:
                    raise ValidationError(f"torque_limit[{joint!r}]", v, "a number > 0 N*m")
                out[self.joint_names.index(joint)] = x
            return out
        value = float(override)
        if not np.isfinite(value) or value <= 0.0:
            raise ValidationError("torque_limit", override, "a number > 0 N*m")
        return np.full(self.nq, value)


# ---------------------------------------------------------------------------- Allegro
_ALLEGRO_FINGERS = {
    "index": "link_3.0_tip",
    "middle": "link_7.0_tip",
    "ring": "link_11.0_tip",
    "thumb": "link_15.0_tip",
}
_ALLEGRO_FINGER_JOINTS = {
    "index": ("joint_0.0", "joint_1.0", "joint_2.0", "joint_3.0"),
    "thumb": ("joint_12.0", "joint_13.0", "joint_14.0", "joint_15.0"),
    "middle": ("joint_4.0", "joint_5.0", "joint_6.0", "joint_7.0"),
    "ring": ("joint_8.0", "joint_9.0", "joint_10.0", "joint_11.0"),
}
# Fingers half-flexed, thumb rotated to face them (Pinocchio order: index, thumb, middle, ring).
_ALLEGRO_PRESHAPE = (0.0, 0.6, 0.6, 0.4, 1.2, 0.4, 0.4, 0.4, 0.0, 0.6, 0.6, 0.4, 0.0, 0.6, 0.6, 0.4)


def _allegro(side: str) -> HandDescription:
    return HandDescription(
        name=f"allegro_{side}",
        source=(
            f"example-robot-data:robots/allegro_hand_description/urdf/allegro_{side}_hand.urdf"
        ),
        fingers=_ALLEGRO_FINGERS,
        finger_joints=_ALLEGRO_FINGER_JOINTS,
        joint_names=ALLEGRO_JOINTS,
        torque_limit_nm=(ALLEGRO_TORQUE_LIMIT_NM,) * 16,
        torque_limit_source=ALLEGRO_TORQUE_SOURCE,
        # The URDF's collision sphere: radius 12 mm at the tip frame's origin; the pad faces
        # the palm side (+x of the distal link) and the dome points along the finger (+z).
        tip=TipDefault(
            "hemisphere", 0.012, None, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 0.0, 1.0)
        ),
        preshape=_ALLEGRO_PRESHAPE,
        # Palm collision box: centre (-0.0093, 0, -0.0475), size 0.0408 x 0.113 x 0.095.
        palm_point=(0.0111, 0.0, 0.03),
        palm_normal=(1.0, 0.0, 0.0),
        opposing="thumb",
        licence="BSD (Wonik Robotics' allegro_hand_description, via example-robot-data)",
        readme=f"hands/allegro_{side}/README.md",
    )


_REGISTRY: dict[str, HandDescription] = {}


def register_hand(description: HandDescription) -> HandDescription:
    """Add a hand to the registry (replacing one of the same name) and return it."""
    if not isinstance(description, HandDescription):
        raise ValidationError("description", description, "a HandDescription")
    _REGISTRY[description.name] = description
    return description


def _register_builtin() -> None:
    from grasp.hands import builtin, more

    for desc in (
        _allegro("right"),
        _allegro("left"),
        *builtin.descriptions(),
        *more.descriptions(),
    ):
        register_hand(desc)


def hands() -> tuple[str, ...]:
    """Names of the registered hands, sorted."""
    return tuple(sorted(_REGISTRY))


def hand(name: str | HandDescription) -> HandDescription:
    """The description of hand ``name``; an unknown name raises, listing the known ones."""
    if isinstance(name, HandDescription):
        return name
    key = str(name).strip().lower().replace("-", "_").replace(" ", "_")
    if key not in _REGISTRY:
        raise UnknownNameError("hand", name, hands())
    return _REGISTRY[key]


# ---------------------------------------------------------------------------- loading
def example_robot_data_share() -> Path:
    """``<prefix>/share`` of the installed example-robot-data (its URDFs use package://)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exn:  # pragma: no cover
        raise UnknownNameError("distribution", "example-robot-data", ()) from exn
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not (share / "example-robot-data").is_dir():  # pragma: no cover - other layouts
        for f in dist.files or ():
            parts = Path(str(f)).parts
            if "example-robot-data" in parts:
                i = parts.index("example-robot-data")
                share = Path(str(dist.locate_file(Path(*parts[:i]))))
                break
    return share


def _split_source(desc: HandDescription) -> tuple[str, str]:
    kind, _, rest = desc.source.partition(":")
    return kind, rest


def urdf_path(name: str | HandDescription) -> Path | None:
    """The URDF file of a hand, or None for a hand built in code."""
    desc = hand(name)
    kind, rest = _split_source(desc)
    if kind == "urdf":
        return Path(rest)
    if kind != "example-robot-data":
        return None
    return example_robot_data_share() / "example-robot-data" / rest


def package_dirs(name: str | HandDescription) -> list[str]:
    """Where a hand's ``package://`` URIs are resolved: its own folders, then example-robot-data."""
    desc = hand(name)
    return [*desc.package_dirs, str(example_robot_data_share())]


def _urdf_files(path: Path, dirs: list[str]) -> list[Path]:
    """A URDF and the mesh files it names (``package://`` URIs resolved in ``dirs``)."""
    files = [path]
    meshes = ElementTree.parse(path).getroot().iter("mesh") if path.is_file() else ()
    roots = [Path(d) for d in dirs]
    for mesh in meshes:
        uri = mesh.get("filename", "")
        if uri.startswith("package://"):
            rel = uri[len("package://") :]
            found = [d / rel for d in roots if (d / rel).is_file()]
            files.append(found[0] if found else roots[-1] / rel)
        elif uri:
            files.append(path.parent / uri)
    return files


def description_files(name: str | HandDescription) -> list[Path]:
    """Every file a hand's description relies on: URDF and meshes (URDF hands), README."""
    desc = hand(name)
    files: list[Path] = []
    path = urdf_path(desc)
    if path is not None:
        files += _urdf_files(path, package_dirs(desc))
    kind, rest = _split_source(desc)
    if kind == "builtin":
        from grasp.hands import more

        for rel in more.SOURCES.get(rest, ()):
            files += _urdf_files(
                example_robot_data_share() / "example-robot-data" / rel, package_dirs(desc)
            )
    if desc.readme:
        files.append(repository_root() / desc.readme)
    return files


def repository_root() -> Path:
    """The folder that holds the bundled ``hands/`` folder (``desc.readme`` is relative to it).

    A source checkout's root for an editable install, the package's ``grasp/resources/``
    folder for an installed wheel: found with :mod:`importlib.resources`
    (:func:`grasp.resources.hands_dir`), so it works from any folder.
    """
    from grasp.resources import hands_dir

    return hands_dir().parent


def model_key(desc: HandDescription) -> tuple[Any, ...]:
    """What a hand's loaded model depends on (the key of the model caches)."""
    return (desc.source, desc.package_dirs, desc.root)


def _load(name: str, with_geometry: bool) -> tuple[Any, Any, Any]:
    desc = hand(name)
    return _load_source(*model_key(desc), with_geometry)


def read_urdf(path: str | Path, package_dirs: Sequence[str] = ()) -> tuple[Any, Any, Any]:
    """``(model, collision, visual)`` of a URDF, read once per file version.

    ``pin.buildModelsFromUrdf`` with ``package_dirs`` and example-robot-data's share folder
    searched for meshes. A whole robot's URDF (a hand cut below a ``root``) takes seconds
    to read with its meshes (G1: 2.8 s), and the inspector, the description and the
    collision checks all need it: they share this read (keyed on the file's path, size and
    modification time). The models are shared: copy them before modifying them.

    Raises:
        ValidationError: Pinocchio cannot read the file (its message is kept).
    """
    p = Path(path).expanduser().resolve()
    stat = p.stat()
    search = (*(str(d) for d in package_dirs), str(example_robot_data_share()))
    try:
        return _read_urdf(str(p), search, (stat.st_mtime_ns, stat.st_size))
    except (RuntimeError, ValueError) as exn:
        raise ValidationError(
            "hand.urdf", str(path), "a URDF Pinocchio can read", detail=str(exn)
        ) from None


@lru_cache(maxsize=16)
def _read_urdf(path: str, search: tuple[str, ...], stamp: tuple[int, int]) -> tuple[Any, Any, Any]:
    return tuple(pin.buildModelsFromUrdf(path, package_dirs=list(search)))


@cache
def _load_source(
    source: str, dirs: tuple[str, ...], root: str | None, with_geometry: bool
) -> tuple[Any, Any, Any]:
    kind, _, rest = source.partition(":")
    if kind == "builtin":
        from grasp.hands import builtin

        if rest in builtin.BUILDERS:
            model = builtin.build(rest)
            return model, (builtin.collision_model(rest, model) if with_geometry else None), None
        from grasp.hands import more

        return more.build(rest, with_geometry)
    if kind == "urdf":
        path = Path(rest)
    elif kind == "example-robot-data":
        path = example_robot_data_share() / "example-robot-data" / rest
    else:
        raise UnknownNameError(
            "hand model source", source, ("example-robot-data:", "urdf:", "builtin:")
        )
    if not path.is_file():
        raise UnknownNameError("model file of hand", str(path), ())
    if with_geometry or root is not None:
        model, collision, visual = read_urdf(path, dirs)
    else:
        model, collision, visual = pin.buildModelFromUrdf(str(path)), None, None
    if root is not None:
        from grasp.hands.custom import subtree

        model, collision, visual = subtree(model, collision, visual, root, str(path))
    return (model, collision, visual) if with_geometry else (model, None, None)


def load_model(name: str | HandDescription) -> pin.Model:
    """The hand's Pinocchio model (fixed base; the base frame is the hand's root link).

    The returned model is shared between calls: copy it (``pin.Model(model)``) before
    modifying it.
    """
    desc = hand(name)
    model = _load_source(*model_key(desc), False)[0]
    _check_model(desc, model)
    return model


def load_models(name: str | HandDescription) -> tuple[pin.Model, Any, Any]:
    """``(model, collision_model, visual_model)`` of a hand.

    URDF meshes are resolved through example-robot-data's ``share`` folder. Hands built in
    code have a collision model of coal primitives
    (:func:`grasp.hands.builtin.collision_model`) and no visual model (None).
    """
    desc = hand(name)
    return _load_source(*model_key(desc), True)


def _check_model(desc: HandDescription, model: pin.Model) -> None:
    names = tuple(model.names[1:])
    if names != desc.joint_names:
        raise ValidationError(
            f"{desc.name}.joint_names", desc.joint_names, f"the model's joints {names}"
        )
    for finger, frame in desc.fingers.items():
        if not model.existFrame(frame):
            raise ValidationError(f"{desc.name}.fingers[{finger!r}]", frame, "a frame of the model")


_register_builtin()
