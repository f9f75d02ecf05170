"""Study files shared by the design, CLI-schema and bad-input tests (one home for each part).

``tests/`` is on ``sys.path`` (it holds the top ``conftest.py``), so a test imports these
with ``from _fixtures import ...``. Every study here is a two-finger pinch of a 0.1 kg box
under gravity and a 0.01 N·m twist; they differ in their design grids.
"""

from __future__ import annotations

from pathlib import Path

#: The disturbance direction of the studies that rank by it (a unit moment about x).
DISTURBANCE = "[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]"


def pinch_task(name: str = "pinch", *, axis: bool = False) -> str:
    """The ``[[tasks]]`` table: a 50 × 40 × 60 mm box pinched along x (hemicylinder axis z)."""
    tail = ", axis = [0.0, 0.0, 1.0]" if axis else ""
    return (
        "[[tasks]]\n"
        f'name = "{name}"\n'
        'object = {shape = "box", size = [0.05, 0.04, 0.06], mass = 0.1}\n'
        "load = {gravity = [0.0, 0.0, -9.81], wrench = [0.0, 0.0, 0.0, 0.01, 0.0, 0.0]}\n"
        "contacts = [\n"
        f"  {{point = [-0.025, 0.0, 0.0], normal = [1.0, 0.0, 0.0]{tail}}},\n"
        f"  {{point = [0.025, 0.0, 0.0], normal = [-1.0, 0.0, 0.0]{tail}}},\n"
        "]\n"
    )


def study_text(
    name: str,
    design: str,
    *,
    disturbance: bool = True,
    envelope: str = "",
    task: str = "pinch",
    axis: bool = False,
) -> str:
    """A study file: ``[study]`` (5 N reference, 20 N budget, 60 N cap), ``design``, the task.

    Args:
        name: The study's name.
        design: The body of its ``[design]`` table (TOML lines).
        disturbance: Rank by the disturbance :data:`DISTURBANCE` too.
        envelope: The body of an ``[envelope]`` table, or empty for none.
        task: The task's name.
        axis: Give the contacts a hemicylinder axis (z).
    """
    lines = ["", "[study]", f'name = "{name}"', "reference_force = 5.0", "force_budget = 20.0"]
    if disturbance:
        lines.append(f"disturbance = {DISTURBANCE}")
    lines += ["max_force = 60.0", "", "[design]", design.strip(), ""]
    if envelope:
        lines += ["[envelope]", envelope.strip(), ""]
    return "\n".join(lines) + "\n" + pinch_task(task, axis=axis)


#: 2 shapes × 2 materials × 3 radii (× 2 lengths for hemicylinders): the design tests.
SMALL_STUDY = study_text(
    "small",
    """
shapes = ["hemisphere", "hemicylinder"]
materials = ["RTV 23", "RTV 240"]
friction = 0.8
radius = [0.005, 0.0076, 0.012]
length = [0.01, 0.02]
""",
    task="pinch-twist",
    axis=True,
)

#: Two hemispheres, one outside the footprint envelope (infeasible): the schema tests.
ENVELOPE_STUDY = study_text(
    "tiny",
    """
shapes = ["hemisphere"]
materials = ["RTV 23"]
friction = 0.8
radius = [0.005, 0.012]
""",
    disturbance=False,
    envelope=(
        "max_footprint = 4.0e-4   # m²: the 12 mm hemisphere (4.5e-4 m²) is outside: infeasible"
    ),
)

#: One 7.6 mm RTV 23 hemisphere: the smallest study (the bad-input tests spoil its lines).
ONE_DESIGN_STUDY = study_text(
    "tiny",
    """
shapes = ["hemisphere"]
materials = ["RTV 23"]
friction = 0.8
radius = [0.0076]
""",
)


def gripper_twist_study(*, law_uncertainty: bool = False) -> str:
    """The parallel gripper's hemicylinder study: a 40 mm, 0.1 kg cube under its weight and a
    4 mN·m twist about the grip axis (y), RTV 23, mu 0.8, a 3 × 3 (R, L) grid under a
    2e-4 m² footprint cap.

    Args:
        law_uncertainty: Give the study ``law_uncertainty = {c = 0.1, gamma = 0.02}``.
    """
    extra = "law_uncertainty = {c = 0.1, gamma = 0.02}\n" if law_uncertainty else ""
    return (
        '[study]\nname = "gripper-twist"\nforce_budget = 20.0\nmax_force = 60.0\n'
        f"{extra}\n"
        '[design]\nshapes = ["hemicylinder"]\nmaterials = ["RTV 23"]\nfriction = 0.8\n'
        "radius = [0.004, 0.008, 0.012]\nlength = [0.008, 0.016, 0.024]\n\n"
        "[envelope]\nradius = [0.004, 0.012]\nlength = [0.008, 0.024]\n"
        "max_footprint = 2.0e-4\n\n"
        '[[tasks]]\nname = "twist"\n'
        'object = {shape = "box", size = [0.04, 0.04, 0.04], mass = 0.1}\n'
        "load = {gravity = [0.0, 0.0, -9.81], wrench = [0.0, 0.0, 0.0, 0.0, 0.004, 0.0]}\n"
        'hand = {name = "parallel_gripper", fingers = ["left", "right"]}\n'
    )


def two_finger_box_problem(urdf: str, hand: str) -> str:
    """A problem file: a 30 mm, 50 g box between the two tips of a URDF hand.

    Args:
        urdf: The ``[hand] urdf`` path, as written in the file.
        hand: The rest of the ``[hand]`` table (TOML lines: ``tips``, limits, position).
    """
    return f"""
[problem]
name = "byo"

[fingertip]
shape = "hemisphere"
radius = 0.01
material = "RTV 1701"
friction = 0.8
model = "power_law"

[object]
shape = "box"
size = [0.03, 0.03, 0.03]
mass = 0.05

[hand]
urdf = "{urdf}"
{hand.strip()}
"""


#: The two-finger test hand of tests/hands/data (two revolute fingers facing each other).
TWO_FINGER_URDF = Path(__file__).parent / "hands" / "data" / "two_finger.urdf"


def coupled_two_finger_urdf(folder: Path) -> Path:
    """The two-finger test hand with its right joint mimicking the left (q_r = q_l).

    Written into ``folder`` as ``coupled.urdf``: one motor drives both fingers.
    """
    text = TWO_FINGER_URDF.read_text().replace(
        '<limit lower="-0.5" upper="0.8" effort="0.8" velocity="5"/>\n  </joint>\n'
        '  <joint name="left_tip_joint"',
        '<limit lower="-0.5" upper="0.8" effort="0.8" velocity="5"/>\n'
        '    <mimic joint="left_joint" multiplier="1" offset="0"/>\n  </joint>\n'
        '  <joint name="left_tip_joint"',
    )
    assert text.count("<mimic") == 1
    urdf = Path(folder) / "coupled.urdf"
    urdf.write_text(text)
    return urdf


def fine_sweep_worst(tmp_path: Path, shape: str, material: str, tasks, settings, envelope, key):
    """Each design's worst task value ``key(row)`` over a 7 × 7 sweep (inf where infeasible).

    The sweep the optimiser's tests compare with: R 4-16 mm, L 8-32 mm, μ = 0.8, serial;
    ``key`` reads a feasible row's metric (``grip_force`` or ``robust_grip_force``).
    """
    import numpy as np

    from grasp.design.space import DesignSpace
    from grasp.design.sweep import run_sweep

    space = DesignSpace(
        shapes=(shape,),
        materials=(material,),
        friction=(0.8,),
        radius=tuple(np.linspace(0.004, 0.016, 7)),
        length=tuple(np.linspace(0.008, 0.032, 7)),
    )
    rows = run_sweep(
        space.designs(),
        tasks,
        settings,
        tmp_path / "fine.sqlite",
        envelope=envelope,
        executor="serial",
        progress=False,
    )
    worst: dict[str, float] = {}
    for r in rows:
        value = key(r) if r.feasible else None
        value = float("inf") if value is None else float(value)
        worst[r.design_key] = max(worst.get(r.design_key, 0.0), value)
    return worst


def optimiser_tasks():
    """The design optimiser tests' two pinches: a 0.01 N·m twist, a load 1 cm off centre."""
    from grasp.design.tasks import make_task

    return (
        make_task(
            "pinch-twist",
            [[-0.025, 0, 0], [0.025, 0, 0]],
            [[1, 0, 0], [-1, 0, 0]],
            [0, 0, -0.981, 0.01, 0, 0],
            axes=[[0, 0, 1], [0, 0, 1]],
        ),
        make_task(
            "pinch-off-centre",
            [[-0.025, 0.01, 0], [0.025, 0.01, 0]],
            [[1, 0, 0], [-1, 0, 0]],
            [0, 0, -2.943, 0, 0, 0],
            axes=[[0, 0, 1], [0, 0, 1]],
        ),
    )


#: The joints the library's placement chose for allegro-cylinder-hemicylinder at the default
#: base pose before it laid hemicylinder axes along the surface (place_fingertips with
#: lay_axes=False still gives them): the index's and middle's axes cross the
#: cylinder at 21 and 24 deg, their ends 0.25 and 0.33 mm off it. Given as q, so that the
#: tests of a crossed hemicylinder keep one whatever the placement does.
CROSSED_Q = [
    -0.350392402541021,
    0.40219345130512046,
    0.8013510840868353,
    0.9392714611022677,
    1.391452458183078,
    0.07881738692280249,
    0.5651905441081356,
    1.3848652472541383,
    -0.4173989281814784,
    0.2651870463761047,
    0.9608485540183461,
    0.9499659694252605,
    -0.40301491193203687,
    0.6000000000000003,
    0.5999999999999996,
    0.4,
]


def crossed_allegro_hemicylinder(factor=None, fingertip=None, q=None):
    """The bundled allegro-cylinder-hemicylinder with its tips crossing the cylinder.

    The file gives a hand pose and joints that lay the tips' axes along the cylinder; this
    is its table at the default base pose (no ``[hand]`` position and rpy) and the joints
    :data:`CROSSED_Q` (the index's and middle's axes cross the cylinder at 21 and 24 deg),
    without its friction safety factor unless ``factor`` is given; ``fingertip`` replaces
    the ``[fingertip]`` table, ``q`` gives other joints.

    Returns:
        ``(data, path)``: the parsed TOML table and the bundled file's path (for
        ``grasp.grasping.problem_file.parse_problem(data, path)``).
    """
    import tomllib

    path = Path(__file__).parents[1] / "problems" / "allegro-cylinder-hemicylinder.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    for key in ("position", "rpy", "q"):
        data["hand"].pop(key)
    data["problem"].pop("friction_safety_factor")
    if factor is not None:
        data["problem"]["friction_safety_factor"] = factor
    if fingertip is not None:
        data["fingertip"] = fingertip
    data["hand"]["q"] = CROSSED_Q if q is None else q
    return data, path


def check_round_trip(g, path: Path, capsys, atol: float) -> dict:
    """A synthesised grasp written to ``path`` gives the same answer through ``grasp solve
    --json`` and ``grasp.solve(g.to_problem())``: objective to 1e-9 relative, normal forces
    to 1e-9 relative and ``atol`` [N]."""
    import json

    import numpy as np
    import pytest

    import grasp
    from grasp.cli import main

    g.write(path)
    assert main(["solve", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "optimal"
    assert d["objective"] == pytest.approx(g.objective, rel=1e-9)
    fz = [c["normal_force"] for c in d["contacts"]]
    np.testing.assert_allclose(fz, g.solution.normal_forces[0], rtol=1e-9, atol=atol)
    again = grasp.solve(g.to_problem())
    assert again.objective == pytest.approx(g.objective, rel=1e-9)
    return d


def check_placed_and_chosen(design, placed, chosen, settings, weight: float, mu: float) -> None:
    """The gripper's closed forms on the cube (docs/design.md): placed from the pre-shape,
    the pads across gravity and friction carries the weight ``m g`` [N]: ``m g / μ``;
    chosen by synthesis, the pads along gravity, the lower one carries the weight and the
    upper one the study's least normal force: ``m g + 2 f_min``."""
    import pytest

    from grasp.design.evaluate import evaluate

    a = evaluate(design, placed, settings)
    b = evaluate(design, chosen, settings)
    assert a.status == "optimal" and b.status == "optimal", (a.reason, b.reason)
    assert a.grip_force == pytest.approx(weight / mu, rel=1e-6)
    f_min = settings.min_force
    assert 0 < f_min < 0.1
    assert b.grip_force == pytest.approx(weight + 2 * f_min, rel=2e-3)
    assert b.grip_force < a.grip_force


def check_line_contacts(g, fingers) -> None:
    """Every hemicylinder tip of synthesised grasp ``g`` lies along the object (a line contact).

    Both ends of each tip's axis within 1e-6 m of the surface
    (:func:`grasp.hands.edges.line_lift_off`), and each contact frame's ``y`` (the patch's
    long side) along that axis.
    """
    import pytest

    from grasp.grasping.build import mounted_hand
    from grasp.grasping.problem_file import parse_problem
    from grasp.hands.edges import line_lift_off

    spec = parse_problem(g.tables)
    hand = mounted_hand(spec)
    hand.forward(g.q)
    for f, frame in zip(fingers, g.frames, strict=True):
        tip = hand.tip(f)
        pose = hand.tip_pose_world(f, g.base_pose)
        axis = pose.rotation @ tip.axis
        lift = line_lift_off(spec.object, pose.act(tip.offset), axis, 0.5 * tip.length)
        assert lift <= 1e-6, (f, lift)  # both axis ends on the surface
        assert abs(frame[:, 1] @ axis) == pytest.approx(1.0, abs=1e-6)


def fd_gap_jacobian(hob, pos, rpy, q, h: float = 1e-6):
    """Central differences of ``hob.gaps`` in the search variable ``x = (p_b, θ_b, q)``.

    Step ``h`` in each coordinate (m, rad or joint units); the base rotation increments
    through :func:`grasp.synthesis.kinematics.rotate_rpy`, as the search applies them.
    """
    import numpy as np

    from grasp.synthesis.kinematics import rotate_rpy

    n = 6 + len(q)
    cols = []
    for j in range(n):
        d = np.zeros(n)
        d[j] = h
        up = hob.gaps(pos + d[:3], rotate_rpy(rpy, d[3:6]), q + d[6:])
        down = hob.gaps(pos - d[:3], rotate_rpy(rpy, -d[3:6]), q - d[6:])
        cols.append((up - down) / (2 * h))
    return np.stack(cols, axis=1)
