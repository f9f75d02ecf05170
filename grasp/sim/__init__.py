"""Checking solved grip forces in MuJoCo (optional extra ``grasp[sim]``).

:func:`build_scene` writes an MJCF scene of the object and the fingertips pushed with the
solved normal forces, :func:`simulate` runs it under the problem's load and says whether the
object is held, :func:`threshold` bisects the smallest force scale that holds. MuJoCo is
imported only when a scene is compiled; without it these raise
``grasp.errors.MissingDependencyError`` with the install command.
"""

from __future__ import annotations

from grasp.sim.scene import SimOptions
from grasp.sim.simulate import SimResult, build_scene, require_mujoco, simulate, threshold

__all__ = ["SimOptions", "SimResult", "build_scene", "require_mujoco", "simulate", "threshold"]
