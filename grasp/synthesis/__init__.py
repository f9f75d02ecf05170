"""Grasp synthesis on the soft-contact model: where should the fingers go (docs/synthesis.md).

:func:`synthesize` searches many starts (hand base poses around the object × pre-shapes),
each improved by a projected-gradient method on the base pose and the joints with the
contacts kept on the surface (:mod:`grasp.synthesis.search`), the objective and its
gradient from the batched engine (:func:`grasp.solvers.batch.solve_contact_sets`) chained
through the Pinocchio contact Jacobians (:mod:`grasp.synthesis.kinematics`). Each grasp
kept is verified by :func:`grasp.solve` on its own problem file and returned in a ranked
:class:`GraspSet`.
"""

from grasp.synthesis.core import (
    DISTINCT_ANGLE,
    DISTINCT_JOINT,
    DISTINCT_POSITION,
    LOCAL_TOL,
    synthesize,
    synthesize_tables,
)
from grasp.synthesis.result import GraspSet, Optimality, SynthesizedGrasp

__all__ = [
    "DISTINCT_ANGLE",
    "DISTINCT_JOINT",
    "DISTINCT_POSITION",
    "LOCAL_TOL",
    "GraspSet",
    "Optimality",
    "SynthesizedGrasp",
    "synthesize",
    "synthesize_tables",
]
