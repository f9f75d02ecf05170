"""Place an Allegro hand's fingertips on a ball, solve the grip forces, print joint torques.

Step by step, what `grasp solve problems/allegro-sphere.toml` does in one line: mount soft
hemispherical fingertips, let the library put thumb, index and middle on a 70 mm ball, take
contact points, frames and Jacobians from the Pinocchio kinematics, solve, and draw.

Run:  python examples/allegro_grasp.py [OUT.png]     (default: a temporary folder)
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # write files only, no window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import grasp  # noqa: E402
from grasp.hands.hand import load_hand, mount  # noqa: E402
from grasp.hands.kinematics import contact_kinematics  # noqa: E402
from grasp.hands.placement import default_base_pose, place_fingertips  # noqa: E402
from grasp.hands.plotting import plot_grasp  # noqa: E402

FINGERS = ("thumb", "index", "middle")


def main(out: Path) -> int:
    # 12 mm RTV 1701 hemispheres on the three fingers (the URDF's tips are 12 mm too).
    tip = grasp.Hemisphere(radius=0.012, material="RTV 1701")
    hand = load_hand("allegro_right")
    for finger in FINGERS:
        hand = mount(hand, finger, tip)

    ball = grasp.Sphere(radius=0.035, mass=0.1)  # m, kg; centred at the world origin
    base = default_base_pose(hand, ball)  # palm 30 mm behind the ball
    q = place_fingertips(hand, ball, FINGERS, base_pose=base)  # least squares, ~0.2 s
    kin = contact_kinematics(hand, q, ball, FINGERS, base_pose=base)
    print("fingertip gaps [mm]:", np.array2string(1e3 * kin.gaps, precision=4))

    contacts = [
        grasp.Contact(
            c.finger,
            c.point_world,
            c.frame_world,  # z: inward normal, world axes
            friction=0.8,
            model="power_law",  # the patch grows with the squeeze: a = c N^gamma
            fingertip=tip,
            jacobian=c.jacobian,  # 6 x 16, world-aligned, at the contact point
        )
        for c in kin.contacts
    ]
    problem = grasp.GraspProblem(
        contacts,
        origin_world=ball.position,
        mass=ball.mass,  # gravity -9.81 m/s^2 along z by default
        wrench=[0, 0, 0, 0, 0, 0.005],  # plus a 5 mN·m twist about world z
        torque_limits=hand.description.torque_limits(),  # 0.7 N·m per joint
        friction_safety_factor=1.2,  # solved with mu/1.2: margin for a robot, as the file
        name="allegro ball, built in Python",
    )
    solution = grasp.solve(problem)
    print(solution.summary())

    print("joint torques [N·m] (Pinocchio order):")
    names = hand.description.joint_names
    for name, tau in zip(names, solution.joint_torques, strict=True):
        print(f"  {name:10s} {tau:+.4f}")

    # The bundled problem file describes the same grasp: the two must agree.
    bundled = Path(__file__).resolve().parents[1] / "problems" / "allegro-sphere.toml"
    if bundled.is_file():
        reference = grasp.solve(grasp.load_problem(bundled))
        print(
            f"same grasp from {bundled.name}: objective {reference.objective:.6f} N "
            f"vs {solution.objective:.6f} N"
        )

    ax = plot_grasp(hand, q, ball, FINGERS, base_pose=base, title="Allegro hand on a 70 mm ball")
    ax.figure.savefig(out, dpi=120)
    plt.close(ax.figure)
    print(f"wrote {out}")
    return 0 if solution.is_optimal() else 1


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp()) / "allegro.png"
    raise SystemExit(main(target))
