"""grasp: grip forces and fingertip design for robot hands with soft fingertips.

SI units throughout (m, N, N·m, kg). Contact sizes follow the power law ``a = c N^γ`` of
the seed paper (Eq. 18) and of Xydas & Kao for hemispheres.

``import grasp`` is cheap: every public name below loads its module (and the heavy
dependencies behind it: scipy, cvxpy, CasADi, Pinocchio, matplotlib) on first use, through
the module ``__getattr__`` of PEP 562.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from grasp._version import __version__ as __version__

#: Public name -> the module that defines it (loaded on first attribute access).
_EXPORTS: dict[str, str] = {
    "Box": "grasp.geometry",
    "Contact": "grasp.grasping.problem",
    "Cylinder": "grasp.geometry",
    "GraspError": "grasp.errors",
    "GraspProblem": "grasp.grasping.problem",
    "GraspSet": "grasp.synthesis",
    "Hemicylinder": "grasp.contact.fingertips",
    "Hemisphere": "grasp.contact.fingertips",
    "KinematicsError": "grasp.errors",
    "Material": "grasp.contact.materials",
    "MeshError": "grasp.errors",
    "MeshObject": "grasp.geometry",
    "PlausibilityWarning": "grasp.errors",
    "PowerLaw": "grasp.contact.power_law",
    "PowerLawFit": "grasp.contact.fitting",
    "ProblemFileError": "grasp.errors",
    "Solution": "grasp.solvers",
    "SolverError": "grasp.errors",
    "Sphere": "grasp.geometry",
    "UnknownNameError": "grasp.errors",
    "ValidationError": "grasp.errors",
    "build_problem": "grasp.grasping.build",
    "critical_force": "grasp.contact.power_law",
    "fit_power_law": "grasp.contact.fitting",
    "force_closure": "grasp.quality",
    "gamma_from_n": "grasp.contact.power_law",
    "load_materials": "grasp.contact.materials",
    "load_problem": "grasp.grasping.build",
    "material": "grasp.contact.materials",
    "materials": "grasp.contact.materials",
    "max_disturbance": "grasp.quality",
    "n_from_gamma": "grasp.contact.power_law",
    "predict_gamma": "grasp.contact.power_law",
    "register_material": "grasp.contact.materials",
    "reproduce_paper": "grasp.paper",
    "slip_margins": "grasp.quality",
    "solve": "grasp.solvers",
    "solve_batch": "grasp.solvers.batch",
    "synthesize": "grasp.synthesis",
    "wrench_space_quality": "grasp.quality",
}

__all__ = [
    "Box",
    "Contact",
    "Cylinder",
    "GraspError",
    "GraspProblem",
    "GraspSet",
    "Hemicylinder",
    "Hemisphere",
    "KinematicsError",
    "Material",
    "MeshError",
    "MeshObject",
    "PlausibilityWarning",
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
    "synthesize",
    "wrench_space_quality",
]


def __getattr__(name: str) -> Any:
    """Load a public name's module on first use and cache the name in this module."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'grasp' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


if TYPE_CHECKING:  # static tools see the names; the interpreter never runs these imports
    from grasp.contact.fingertips import Hemicylinder, Hemisphere
    from grasp.contact.fitting import PowerLawFit, fit_power_law
    from grasp.contact.materials import (
        Material,
        load_materials,
        material,
        materials,
        register_material,
    )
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
        MeshError,
        PlausibilityWarning,
        ProblemFileError,
        SolverError,
        UnknownNameError,
        ValidationError,
    )
    from grasp.geometry import Box, Cylinder, MeshObject, Sphere
    from grasp.grasping.build import build_problem, load_problem
    from grasp.grasping.problem import Contact, GraspProblem
    from grasp.paper import reproduce_paper
    from grasp.quality import force_closure, max_disturbance, slip_margins, wrench_space_quality
    from grasp.solvers import Solution, solve
    from grasp.solvers.batch import solve_batch
    from grasp.synthesis import GraspSet, synthesize
