"""Geometry every layer needs: objects to grasp, rotations, contact frames, the grasp map.

The bottom layer of grasp: it imports nothing from the rest of the library but
:mod:`grasp.errors` and :mod:`grasp._validation`, so contact mechanics, hands, the grasp
problem and the solvers can all build on it (docs/architecture.md).
"""

from grasp.geometry.grasp_map import contact_wrench_map, grasp_map
from grasp.geometry.mesh import MeshObject
from grasp.geometry.objects import Box, Cylinder, GraspObject, Sphere, object_from_dict
from grasp.geometry.rotations import FRAME_TOLERANCE, contact_frame, rpy_to_matrix, skew

__all__ = [
    "Box",
    "Cylinder",
    "FRAME_TOLERANCE",
    "GraspObject",
    "MeshObject",
    "Sphere",
    "contact_frame",
    "contact_wrench_map",
    "grasp_map",
    "object_from_dict",
    "rpy_to_matrix",
    "skew",
]
