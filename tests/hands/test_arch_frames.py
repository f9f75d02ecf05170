"""The frame builders left after issue 15: each on Pinocchio or the one contact_frame.

Every builder is compared with an independent closed form or Pinocchio: the symbolic
rotation of the CasADi FK with ``pin.exp3`` and ``pin.rpy.rpyToMatrix``, the drawn frames
with the projections they are defined by and with ``pin.Quaternion.FromTwoVectors``.
"""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from grasp.geometry import contact_frame
from grasp.hands.casadi_fk import _rotation
from grasp.viz.html import _frame_along_y
from grasp.viz.scene import _perpendicular, tip_local_frame

RNG = np.random.default_rng(15)
VECTORS = [RNG.normal(size=3) for _ in range(25)] + [s * e for s in (1, -1) for e in np.eye(3)]


def _unit(v):
    return np.asarray(v, float) / np.linalg.norm(v)


def _is_rotation(R, tol=1e-12):
    return np.allclose(R.T @ R, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1.0) < tol


def _numeric_rotation(axis):
    theta = ca.SX.sym("theta")
    return ca.Function("R", [theta], [_rotation(axis, theta)])


@pytest.mark.parametrize("k", range(8))
def test_casadi_rotation_is_pinocchio_exp3(k):
    axis = RNG.normal(size=3) * RNG.uniform(0.2, 3.0)  # not unit: normalised inside
    R = _numeric_rotation(axis)
    for theta in (-2.9, -0.4, 0.0, 1e-3, 0.7, 3.1):
        want = pin.exp3(_unit(axis) * theta)
        assert np.abs(np.array(R(theta)) - want).max() < 1e-14


@pytest.mark.parametrize("i", range(3))
def test_casadi_rotation_about_world_axes_is_rpy(i):
    R = _numeric_rotation(np.eye(3)[i])
    for theta in (-1.3, 0.25, 2.0):
        rpy = np.zeros(3)
        rpy[i] = theta
        assert np.abs(np.array(R(theta)) - pin.rpy.rpyToMatrix(rpy)).max() < 1e-14


def test_perpendicular_is_the_contact_frames_minus_x_and_the_old_closed_form():
    for v in VECTORS:
        v = _unit(v)
        u = _perpendicular(v)
        seed = np.eye(3)[int(np.argmin(np.abs(v)))]
        old = np.cross(v, seed) / np.linalg.norm(np.cross(v, seed))
        assert np.abs(u - old).max() < 1e-15
        assert abs(u @ v) < 1e-15 and abs(np.linalg.norm(u) - 1.0) < 1e-15


def test_frame_along_y_maps_y_to_the_direction_like_from_two_vectors():
    ey = np.array([0.0, 1.0, 0.0])
    for v in VECTORS:
        R = _frame_along_y(3.0 * v)
        d = _unit(v)
        assert _is_rotation(R)
        q = pin.Quaternion.FromTwoVectors(ey, d).matrix()
        assert np.abs(R @ ey - q @ ey).max() < 1e-12
        # the columns the arrows were drawn with before: (d x u, d, u), u = d x e / |d x e|
        seed = np.eye(3)[int(np.argmin(np.abs(d)))]
        u = _unit(np.cross(d, seed))
        assert np.abs(R - np.column_stack([np.cross(d, u), d, u])).max() < 1e-15


@pytest.mark.parametrize("shape", ["hemisphere", "hemicylinder"])
def test_tip_local_frame_is_the_contact_frame_of_its_definition(shape):
    for a in VECTORS[:10]:
        for p in VECTORS[10:20]:
            R = tip_local_frame(shape, a, p)
            assert _is_rotation(R)
            au, pu = _unit(a), _unit(p)
            if shape == "hemicylinder":
                # y the axis, z the pole made perpendicular to it
                assert np.abs(R[:, 1] - au).max() < 1e-14
                assert np.abs(R[:, 2] - _unit(pu - (pu @ au) * au)).max() < 1e-14
            else:
                # z the pole, y the axis made perpendicular to it
                assert np.abs(R[:, 2] - pu).max() < 1e-14
                assert np.abs(R[:, 1] - _unit(au - (au @ pu) * pu)).max() < 1e-14
            assert np.abs(np.cross(R[:, 1], R[:, 2]) - R[:, 0]).max() < 1e-14


@pytest.mark.parametrize("shape", ["hemisphere", "hemicylinder"])
def test_tip_local_frame_parallel_axis_and_pole_still_gives_a_frame(shape):
    for v in VECTORS:
        R = tip_local_frame(shape, v, 2.0 * v)
        assert _is_rotation(R)
        d = _unit(v)
        col = 1 if shape == "hemicylinder" else 2
        assert np.abs(R[:, col] - d).max() < 1e-14
        assert np.abs(R - contact_frame(R[:, 2], R[:, 1])).max() < 1e-14


def test_trifinger_lower_link_capsules_lie_along_their_links():
    from grasp.hands import more

    model, collision, _ = more.trifinger(True)
    ez = np.array([0.0, 0.0, 1.0])
    seen = 0
    for deg in more.TRIFINGER_ANGLES:
        tip = model.frames[model.getFrameId(f"finger_tip_link_{deg}")].placement.translation
        g = next(g for g in collision.geometryObjects if g.name == f"finger_lower_link_{deg}_0")
        R = g.placement.rotation
        axis = _unit(tip)
        assert _is_rotation(R)
        assert np.abs(R @ ez - axis).max() < 1e-12  # the capsule's axis along the link
        # the smallest such rotation (Rodrigues about z x axis), as built before
        v, c = np.cross(ez, axis), float(ez @ axis)
        K = pin.skew(v)
        assert np.abs(R - (np.eye(3) + K + K @ K / (1.0 + c))).max() < 1e-14
        seen += 1
    assert seen == 3
