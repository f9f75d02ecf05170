"""grasp: grip forces and fingertip design for robot hands with soft fingertips.

SI units throughout (m, N, N·m, kg). Contact sizes follow the power law ``a = c N^γ`` of
the seed paper (Eq. 18) and of Xydas & Kao for hemispheres.
"""

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.contact.fitting import PowerLawFit, fit_power_law
from grasp.contact.materials import Material, load_materials, material, materials, register_material
from grasp.contact.power_law import (
    PowerLaw,
    critical_force,
    gamma_from_n,
    n_from_gamma,
    predict_gamma,
)
from grasp.errors import (
    GraspError,
    KinematicsError,
    ProblemFileError,
    SolverError,
    UnknownNameError,
    ValidationError,
)
from grasp.geometry import Box, Cylinder, Sphere
from grasp.grasping.build import build_problem, load_problem
from grasp.grasping.problem import Contact, GraspProblem
from grasp.quality import force_closure, max_disturbance, slip_margins, wrench_space_quality
from grasp.solvers import Solution, solve
from grasp.solvers.batch import solve_batch

__version__ = "0.1.0"

__all__ = [
    "Box",
    "Contact",
    "Cylinder",
    "GraspError",
    "GraspProblem",
    "Hemicylinder",
    "Hemisphere",
    "KinematicsError",
    "Material",
    "PowerLaw",
    "PowerLawFit",
    "ProblemFileError",
    "Solution",
    "SolverError",
    "Sphere",
    "UnknownNameError",
    "ValidationError",
    "build_problem",
    "critical_force",
    "fit_power_law",
    "force_closure",
    "gamma_from_n",
    "load_materials",
    "load_problem",
    "material",
    "materials",
    "max_disturbance",
    "n_from_gamma",
    "predict_gamma",
    "register_material",
    "reproduce_paper",
    "slip_margins",
    "solve",
    "solve_batch",
    "wrench_space_quality",
]


def __getattr__(name: str):  # matplotlib loads only when the paper figures are asked for
    if name == "reproduce_paper":
        from grasp.paper import reproduce_paper

        return reproduce_paper
    raise AttributeError(f"module 'grasp' has no attribute {name!r}")
