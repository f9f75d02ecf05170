"""The grasp map (moved to :mod:`grasp.geometry.grasp_map`; this path re-exports it)."""

from grasp.geometry.grasp_map import contact_wrench_map, grasp_map
from grasp.geometry.rotations import FRAME_TOLERANCE, contact_frame, skew

__all__ = ["FRAME_TOLERANCE", "contact_frame", "contact_wrench_map", "grasp_map", "skew"]
