"""The grasp: contacts, the grip-force problem, problem files and their builders.

Public modules: :mod:`.problem` (:class:`Contact`, :class:`GraspProblem`),
:mod:`.problem_file` (TOML reading and validation) and :mod:`.build` (files and hand
configurations to problems). Objects, frames and the grasp map are in :mod:`grasp.geometry`
(the old paths ``grasp.grasping.objects`` and ``grasp.grasping.grasp_map`` re-export them).
"""

from grasp.grasping.build import build_problem, load_problem, problems_from_hand
from grasp.grasping.problem import OBJECTIVES, Contact, GraspProblem, pinch
from grasp.grasping.problem_file import ProblemSpec, parse_problem, read_problem_file

__all__ = [
    "Contact",
    "GraspProblem",
    "OBJECTIVES",
    "ProblemSpec",
    "build_problem",
    "load_problem",
    "parse_problem",
    "pinch",
    "problems_from_hand",
    "read_problem_file",
]
