"""Objects to grasp (moved to :mod:`grasp.geometry.objects`; this path re-exports them)."""

from grasp.geometry.objects import Box, Cylinder, GraspObject, Sphere, object_from_dict
from grasp.geometry.rotations import rpy_to_matrix

__all__ = ["Box", "Cylinder", "GraspObject", "Sphere", "object_from_dict", "rpy_to_matrix"]
