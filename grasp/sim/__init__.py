"""Checking solved grip forces in MuJoCo (optional extra ``grasp[sim]``).

:func:`build_scene` writes an MJCF scene of the object and the fingertips pushed with the
solved normal forces, :func:`simulate` runs it under the problem's load and says whether the
object is held, :func:`threshold` bisects the smallest force scale that holds, and
:func:`six_axis` runs the benchmarks' six-direction disturbance protocol. MuJoCo is
imported only when a scene is compiled; without it these raise
``grasp.errors.MissingDependencyError`` with the install command.
"""

from __future__ import annotations

from grasp.sim.protocol import ProtocolResult, six_axis, six_axis_options
from grasp.sim.scene import SimOptions, build_scene
from grasp.sim.simulate import SimResult, require_mujoco, simulate, threshold

__all__ = [
    "ProtocolResult",
    "SimOptions",
    "SimResult",
    "build_scene",
    "require_mujoco",
    "simulate",
    "six_axis",
    "six_axis_options",
    "threshold",
]
