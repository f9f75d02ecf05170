"""Solve two pinches and compare each with its closed form.

1. Weight: two point contacts with friction μ hold a ball of weight W. Each finger's
   friction carries W/2, so each normal force is N = W/(2μ).
2. Torsion: two soft hemispheres resist a twist T about the pinch axis. Each carries T/2 as
   torsion, and the power-law patch gives m_max = c_k μ c N^(1+γ) (theory §4), so
   N = (T / (2 c_k μ c))^(1/(1+γ)).

Run:  python examples/pinch_closed_form.py
"""

import numpy as np

import grasp
from grasp.geometry import contact_frame


def pinch_contacts(width, **contact_options):
    """Two opposing contacts at x = ±width/2, pushing towards the object's centre."""
    contacts = []
    for name, x in (("left", -width / 2), ("right", width / 2)):
        inward = [-np.sign(x), 0.0, 0.0]  # z of the contact frame points into the object
        contacts.append(
            grasp.Contact(name, [x, 0.0, 0.0], contact_frame(inward), **contact_options)
        )
    return contacts


def weight_pinch():
    mu, mass, g = 0.5, 0.1, 9.81  # -, kg, m/s^2
    problem = grasp.GraspProblem(pinch_contacts(0.06, friction=mu, model="point"), mass=mass)
    solution = grasp.solve(problem)
    expected = mass * g / (2 * mu)  # N per finger
    return solution, expected


def torsion_pinch():
    mu, twist = 1.0, 0.02  # -, N·m about the pinch axis (world x)
    tip = grasp.Hemisphere(radius=7.6e-3, material="RTV 23")  # the calibration size
    contacts = pinch_contacts(0.05, friction=mu, model="power_law", fingertip=tip)
    problem = grasp.GraspProblem(contacts, wrench=[0, 0, 0, twist, 0, 0])
    solution = grasp.solve(problem)  # non-convex: the sequential conic method
    c, gamma, ck = tip.law.c, tip.gamma, tip.torsion_coefficient
    expected = (twist / (2 * ck * mu * c)) ** (1 / (1 + gamma))
    return solution, expected


def report(title, solution, expected):
    residuals = solution.verify()  # recomputed from the exact contact models
    forces = solution.normal_forces[0]  # (contacts,) in N, load case 0
    rel = np.max(np.abs(forces - expected)) / expected
    print(f"{title}: status {solution.status}, solver {solution.solver}")
    print(f"  normal forces [N]  {np.array2string(forces, precision=6)}")
    print(f"  closed form   [N]  {expected:.6f}")
    print(f"  closed-form agreement: relative error {rel:.1e}")
    print(
        f"  residuals: equilibrium {residuals.equilibrium:.1e} N, contact {residuals.contact:.1e} N"
    )
    return rel


if __name__ == "__main__":
    worst = max(
        report("weight pinch (N = W/(2 mu))", *weight_pinch()),
        report("torsion pinch (N = (T/(2 c_k mu c))^(1/(1+gamma)))", *torsion_pinch()),
    )
    print("OK" if worst < 1e-5 else "MISMATCH", f"worst relative error {worst:.1e}")
    raise SystemExit(0 if worst < 1e-5 else 1)
