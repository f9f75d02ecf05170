"""One formulation per cone family, found by the contact kind (docs/architecture.md).

Each file of this package holds everything the solvers need of one cone family
(:class:`~grasp.solvers.formulations.base.Formulation`). A model's formulation is the one of
its kind's cone family (:attr:`grasp.contact.kinds.ContactKind.cone`, read from the kind
registry): a new kind of an existing family is one file in :mod:`grasp.contact.kinds` and
no solver change. A model type with a formulation of its own (a new family) is given one
with :func:`register`.
"""

from __future__ import annotations

from typing import Any

from grasp.contact.kinds import CONES
from grasp.contact.kinds import find as find_kind
from grasp.errors import SolverError
from grasp.solvers.formulations.base import MAX_SLOPE, Formulation
from grasp.solvers.formulations.fixed_patch import FixedPatchFormulation
from grasp.solvers.formulations.hemicylinder import HemicylinderFormulation
from grasp.solvers.formulations.point import PointFormulation
from grasp.solvers.formulations.power_law import PowerLawFormulation

_REGISTRY: dict[type, Formulation] = {}

#: The formulation of each cone family of :data:`grasp.contact.kinds.CONES`.
BY_CONE: dict[str, Formulation] = {
    "point": PointFormulation(),
    "ellipsoid": FixedPatchFormulation("ellipsoid"),
    "linear": FixedPatchFormulation("linear"),
    "power_law": PowerLawFormulation(),
    "hemicylinder": HemicylinderFormulation(),
}
if tuple(BY_CONE) != CONES:  # pragma: no cover - a new family without its formulation
    raise SolverError(f"formulations for the cone families {CONES}, got {tuple(BY_CONE)}")


def register(model_type: type, formulation: Formulation) -> Formulation:
    """Make ``formulation`` the one solvers use for models of ``model_type`` (and subclasses)."""
    _REGISTRY[model_type] = formulation
    return formulation


def formulation_of(model: Any) -> Formulation:
    """The formulation of a contact model.

    A type given its own formulation (:func:`register`) first; then the cone family of the
    model's kind (the kind registry); then the nearest registered base class.

    Raises:
        SolverError: neither the model's type nor its name has a formulation.
    """
    found = _REGISTRY.get(type(model))
    if found is not None:
        return found
    kind = find_kind(getattr(model, "name", None))
    if kind is not None:
        return BY_CONE[kind.cone]
    for base in type(model).__mro__[1:]:
        if base in _REGISTRY:
            return _REGISTRY[base]
    raise SolverError(f"no solver formulation registered for model {type(model).__name__}")


__all__ = ["BY_CONE", "MAX_SLOPE", "Formulation", "formulation_of", "register"]
