"""Contact kinds: one module per kind, each registering a :class:`ContactKind`.

The registry (:mod:`grasp.contact.kinds.registry`) is the single source of truth of what a
model name means: the problem-file reader, :func:`make_model`, ``grasp schema``, the solvers'
choice of formulation (by the kind's cone family), the batched engine and the MuJoCo scenes
read it. A new kind is one module here plus its line in the import list below
(docs/architecture.md, "How to add a contact kind").
"""

# isort: off
# The import list: each module registers its kind, in this order (the order of names()).
from grasp.contact.kinds import point, fixed_patch, power_law, hemicylinder  # noqa: F401
from grasp.contact.kinds import linear_torsion  # noqa: F401

# isort: on
from grasp.contact.kinds.linear_torsion import LinearTorsion
from grasp.contact.kinds.registry import (
    CONES,
    PATCH_LAW_CONES,
    ContactKind,
    Parameter,
    file_names,
    find,
    kind,
    make_model,
    names,
    parameter_keys,
    register,
)

__all__ = [
    "CONES",
    "PATCH_LAW_CONES",
    "ContactKind",
    "LinearTorsion",
    "Parameter",
    "file_names",
    "find",
    "kind",
    "make_model",
    "names",
    "parameter_keys",
    "register",
]
