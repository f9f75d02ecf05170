"""One formulation per contact kind, found by the model's type (docs/architecture.md).

Each file of this package holds everything the solvers need of one kind
(:class:`~grasp.solvers.formulations.base.Formulation`). A new contact model is one new
model class, one new file here and one :func:`register` call; no solver changes.
"""

from __future__ import annotations

from typing import Any

from grasp.contact.models import FixedPatch, HemicylinderPatch, PointContact, PowerLawPatch
from grasp.errors import SolverError
from grasp.solvers.formulations.base import MAX_SLOPE, Formulation
from grasp.solvers.formulations.fixed_patch import FixedPatchFormulation
from grasp.solvers.formulations.hemicylinder import HemicylinderFormulation
from grasp.solvers.formulations.point import PointFormulation
from grasp.solvers.formulations.power_law import PowerLawFormulation

_REGISTRY: dict[type, Formulation] = {}


def register(model_type: type, formulation: Formulation) -> Formulation:
    """Make ``formulation`` the one solvers use for models of ``model_type`` (and subclasses)."""
    _REGISTRY[model_type] = formulation
    return formulation


def formulation_of(model: Any) -> Formulation:
    """The formulation of a contact model (its type or nearest registered base class).

    Raises:
        SolverError: no formulation is registered for the model's type.
    """
    found = _REGISTRY.get(type(model))
    if found is not None:
        return found
    for base in type(model).__mro__[1:]:
        if base in _REGISTRY:
            return _REGISTRY[base]
    raise SolverError(f"no solver formulation registered for model {type(model).__name__}")


register(PointContact, PointFormulation())
register(FixedPatch, FixedPatchFormulation())
register(PowerLawPatch, PowerLawFormulation())
register(HemicylinderPatch, HemicylinderFormulation())

__all__ = ["MAX_SLOPE", "Formulation", "formulation_of", "register"]
