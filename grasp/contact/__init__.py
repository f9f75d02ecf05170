"""Contact mechanics of soft fingertips: power law, fits, materials, fingertips, patch limits.

Public modules: :mod:`.power_law`, :mod:`.fitting`, :mod:`.materials`, :mod:`.fingertips`,
:mod:`.patch` (the patch formulas of theory §4) and :mod:`.models` (the wrench models the
solvers use). The function ``materials()`` stays in its module (its name is the module's).
This package depends only on :mod:`grasp.geometry` and :mod:`grasp.errors`.
"""

from grasp.contact.fingertips import Fingertip, Hemicylinder, Hemisphere
from grasp.contact.fitting import PowerLawFit, fit_power_law
from grasp.contact.kinds import LinearTorsion, make_model
from grasp.contact.materials import Material, load_materials, material, register_material
from grasp.contact.models import (
    ContactModel,
    FixedPatch,
    HemicylinderPatch,
    PointContact,
    PowerLawPatch,
)
from grasp.contact.power_law import (
    PowerLaw,
    critical_force,
    gamma_from_n,
    n_from_gamma,
    predict_gamma,
)

__all__ = [
    "ContactModel",
    "Fingertip",
    "FixedPatch",
    "Hemicylinder",
    "HemicylinderPatch",
    "Hemisphere",
    "LinearTorsion",
    "Material",
    "PointContact",
    "PowerLaw",
    "PowerLawFit",
    "PowerLawPatch",
    "critical_force",
    "fit_power_law",
    "gamma_from_n",
    "load_materials",
    "make_model",
    "material",
    "n_from_gamma",
    "predict_gamma",
    "register_material",
]
