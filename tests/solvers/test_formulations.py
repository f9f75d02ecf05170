"""Contact-kind formulations: the registry, the torsion arm's dialects, and a made-up fifth model.

The fifth model (a rigid flat disk under uniform pressure, torsion arm ``e = 2r/3``) is
defined here with its formulation and one ``register`` call, touching no library file; the
solvers must then solve it, and agree with the equivalent built-in fixed patch.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import casadi as ca
import numpy as np
import pytest

from grasp.contact import patch
from grasp.contact.fingertips import Hemicylinder
from grasp.contact.models import ContactModel, FixedPatch, ellipsoid_norm
from grasp.grasping.problem import Contact, GraspProblem
from grasp.solvers import solve
from grasp.solvers.formulations import Formulation, formulation_of, register
from grasp.solvers.formulations.fixed_patch import fixed_patch_spec

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from grasps import grasp_geometry  # noqa: E402


@dataclass(frozen=True)
class RigidDisk(ContactModel):
    """Made-up kind: a rigid disk of radius r, uniform pressure: ``e = 2r/3``."""

    mu: float
    radius: float
    name: ClassVar[str] = "rigid_disk"
    selection: ClassVar[tuple[int, ...]] = (0, 1, 2, 5)
    convex: ClassVar[bool] = True

    def torsion_arm(self, f_z: float) -> float:
        return 2.0 * self.radius / 3.0

    def _violation(self, w: list[float]) -> float:
        stray = max(abs(w[3]), abs(w[4])) / self.radius
        return max(0.0, ellipsoid_norm(w, self.torsion_arm(1.0)) - self.mu * w[2], -w[2], stray)


class RigidDiskFormulation(Formulation):
    def convex_spec(self, model, name=""):
        return fixed_patch_spec("ellipsoid", model.torsion_arm(1.0))


register(RigidDisk, RigidDiskFormulation())


def _problem(models) -> GraspProblem:
    points, frames, wrench = grasp_geometry(5)
    contacts = [
        Contact(f"c{i}", p, R, friction=m.mu, model=m)
        for i, (p, R, m) in enumerate(zip(points, frames, models, strict=True))
    ]
    return GraspProblem(contacts, wrench=wrench)


def test_a_fifth_model_is_solved_by_every_path_that_takes_its_formulation():
    r, mu = 0.004, 0.8
    disk = _problem([RigidDisk(mu, r)] * 4)
    twin = _problem([FixedPatch(mu, 2.0 * r / 3.0, "ellipsoid")] * 4)
    ref = solve(twin, "clarabel")
    assert ref.status == "optimal"
    for method in ("clarabel", "sequential", "ipopt"):
        sol = solve(disk, method)
        assert sol.status == "optimal", (method, sol.message)
        assert abs(sol.objective - ref.objective) <= 1e-6 * ref.objective, method
        res = sol.verify()
        assert max(res.equilibrium, res.contact) <= 1e-7, method


def test_registry_finds_each_kind_and_refuses_an_unknown_one():
    from grasp.errors import SolverError

    assert isinstance(formulation_of(RigidDisk(1.0, 0.01)), RigidDiskFormulation)

    @dataclass(frozen=True)
    class Unregistered(ContactModel):
        mu: float
        name: ClassVar[str] = "nope"
        selection: ClassVar[tuple[int, ...]] = (0, 1, 2)
        convex: ClassVar[bool] = True

        def _violation(self, w):
            return 0.0

    with pytest.raises(SolverError, match="Unregistered"):
        formulation_of(Unregistered(1.0))


@pytest.mark.parametrize("pressure", ["hertz", "uniform"])
@pytest.mark.parametrize("a_over_b", [0.05, 0.3, 1.0, 2.5])
def test_rectangle_torsion_arm_floats_and_casadi_agree(pressure, a_over_b):
    b = 0.0076
    a = a_over_b * b
    x = ca.SX.sym("a")
    f = ca.Function("e", [x], [patch.rectangle_torsion_arm(x, b, pressure)])
    numeric = patch.rectangle_torsion_arm(a, b, pressure)
    assert abs(float(f(a)) - numeric) <= 1e-12 * numeric
    assert numeric == pytest.approx(b * patch.rectangle_torsion_ratio(a, b, pressure), rel=1e-15)


def test_hemicylinder_casadi_arm_matches_the_fingertip():
    tip = Hemicylinder(0.0076, 0.0152, "RTV 1701")
    model = Contact(  # a hemicylinder contact's model
        "c", [0, 0, 0], np.eye(3), friction=1.0, model="power_law", fingertip=tip
    ).wrench_model
    form = formulation_of(model)
    fz = ca.SX.sym("f")
    e = ca.Function("e", [fz], [form.casadi_arm(model, fz)])
    for f in (0.1, 1.0, 10.0):
        assert abs(float(e(f)) - model.torsion_arm(f)) <= 1e-10 * model.torsion_arm(f)
    assert math.isclose(model.torsion_arm(1.0), tip.torsion_arm(1.0), rel_tol=1e-12)
