"""Move contacts on an object's surface to lower the grip force, by projected gradient steps.

Four soft fingertips (RTV 1701 hemispheres, exact power-law patches, μ = 0.8) hold an
object under two load cases (its weight plus a sideways push, and its weight plus a
twist). The contact points are parameterised on the surface:

- **sphere** (radius 20 mm): each contact's azimuth and elevation, the frame's normal the
  inward radius;
- **box** (60 × 80 × 50 mm): two contacts on each x face, each at (y, z) on its face, kept
  1 cm inside the edges by projection (clipping).

`solve_contact_sets(..., gradients=True)` gives the optimal total normal force J* and its
gradient with respect to every contact point and frame; the chain rule through the surface
parameterisation (the frame's derivative by central differences of the geometry, not of
J) gives ∂J*/∂θ. Each step tries eight step lengths in one batched call (the first moves
the furthest parameter by 0.1 rad or 4 mm, then halvings) and keeps the longest that
satisfies Armijo's decrease condition, so the objective decreases monotonically; the run
stops when no trial decreases it enough, a step gains less than 1e-7 relative, or after
MAX_STEPS steps. The final
grasp is verified: every optimal row of the batch has passed the exact check, and it is
solved once more one by one with `grasp.solve`.

Run:  python examples/refine_grasp.py [FIGURE.png [MAX_STEPS]]   (refine_grasp.png, 60)
"""

import sys

import matplotlib.pyplot as plt
import numpy as np

import grasp
from grasp.grasping.grasp_map import contact_frame
from grasp.solvers.batch import solve_contact_sets

TIP = grasp.Hemisphere(radius=0.0076, material="RTV 1701")
MU = 0.8
RADIUS = 0.02  # m
HALF = np.array([0.03, 0.04, 0.025])  # box half-edges [m]
MARGIN = 0.01  # m, contacts stay this far inside the box faces' edges
LOADS = np.array(
    [
        [0.0, 1.0, -4.9, 0.0, 0.0, 0.0],  # weight and a push [N, N·m]
        [0.0, 0.0, -4.9, 0.0, 0.0, 0.05],  # weight and a twist about z
    ]
)


def sphere_geometry(theta):
    """Points (k, 3) and frames (k, 3, 3) from (azimuth, elevation) pairs (k, 2) [rad]."""
    a, e = theta[:, 0], theta[:, 1]
    P = RADIUS * np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=1)
    F = np.array([contact_frame(-p / RADIUS, [0.0, 0.0, 1.0]) for p in P])
    return P, F


SIDES = np.array([-1.0, -1.0, 1.0, 1.0])  # which x face each box contact is on


def box_geometry(theta):
    """Points and frames from (y, z) on the x faces (k, 2) [m]."""
    P = np.column_stack([SIDES * HALF[0], theta[:, 0], theta[:, 1]])
    F = np.array([contact_frame([-s, 0.0, 0.0]) for s in SIDES])
    return P, F


def box_project(theta):
    lim = HALF[1:] - MARGIN
    return np.clip(theta, -lim, lim)


def template(P, F):
    contacts = [
        grasp.Contact(f"f{i}", p, R, friction=MU, model="power_law", fingertip=TIP)
        for i, (p, R) in enumerate(zip(P, F, strict=True))
    ]
    return grasp.GraspProblem(contacts, wrench=LOADS, name="refine")


def batch(geometry, thetas, t, gradients=False):
    geo = [geometry(th) for th in thetas]
    P = np.array([g[0] for g in geo])
    F = np.array([g[1] for g in geo])
    W = np.broadcast_to(LOADS, (len(thetas), *LOADS.shape))
    return P, F, solve_contact_sets(t, P, F, W, gradients=gradients)


def parameter_gradient(geometry, theta, res, h=1e-7):
    """∂J*/∂θ by the chain rule: analytic ∂J*/∂p, ∂J*/∂R times the geometry's derivative."""
    g = np.zeros_like(theta)
    for idx in np.ndindex(theta.shape):
        d = np.zeros_like(theta)
        d[idx] = h
        Pp, Fp = geometry(theta + d)
        Pm, Fm = geometry(theta - d)
        dP, dF = (Pp - Pm) / (2 * h), (Fp - Fm) / (2 * h)
        g[idx] = np.sum(res.d_objective_d_points[0] * dP) + np.sum(res.d_objective_d_frames[0] * dF)
    return g


def refine(name, geometry, theta, project=lambda th: th, scale=1.0, steps=60):
    P, F, res = batch(geometry, [theta], template(*geometry(theta)), gradients=True)
    t = template(P[0], F[0])
    J = res.objective[0]
    history = [J]
    print(f"{name}: step 0  J = {J:.6f} N")
    start = theta.copy()
    for step in range(1, steps + 1):
        g = parameter_gradient(geometry, theta, res)
        # the first trial moves the furthest parameter by ``scale``; then halvings
        lengths = scale / max(np.abs(g).max(), 1e-300) * 0.5 ** np.arange(8)
        trials = [project(theta - s * g) for s in lengths]
        _, _, tr = batch(geometry, trials, t)
        armijo = [
            tr.found[j] and tr.objective[j] <= J - 1e-4 * np.sum(g * (theta - trials[j]))
            for j in range(len(trials))
        ]
        if not any(armijo):
            break
        j = armijo.index(True)
        if J - tr.objective[j] < 1e-7 * J:
            break
        theta = trials[j]
        P, F, res = batch(geometry, [theta], t, gradients=True)
        assert res.objective[0] <= J  # monotone decrease
        J = res.objective[0]
        history.append(J)
        print(f"{name}: step {step}  J = {J:.6f} N")
    # verify the final grasp one by one, on problem objects, with the exact check
    sol = grasp.solve(template(P[0], F[0]))
    check = sol.verify(1e-7)
    print(
        f"{name}: {history[0]:.6f} N -> {J:.6f} N in {len(history) - 1} steps; "
        f"verified optimum {sol.status}, grasp.solve gives {sol.objective:.6f} N "
        f"(residuals ok: {check.ok})"
    )
    monotone = all(b <= a for a, b in zip(history, history[1:], strict=False))
    print(f"{name}: monotone decrease: {monotone}")
    return start, theta, history


def main(out: str, steps: int = 60) -> int:
    sphere0 = np.array([[0.3, 0.0], [np.pi - 0.4, 0.3], [np.pi, -0.2], [np.pi + 0.5, 0.1]])
    box0 = np.array([[0.02, -0.01], [-0.02, 0.01], [0.025, 0.01], [-0.01, -0.005]])
    s0, s1, sh = refine("sphere", sphere_geometry, sphere0, scale=0.1, steps=steps)  # rad
    b0, b1, bh = refine("box", box_geometry, box0, box_project, scale=0.004, steps=steps)
    fig = plt.figure(figsize=(11, 4))
    for col, (name, geometry, a, b) in enumerate(
        [("sphere", sphere_geometry, s0, s1), ("box", box_geometry, b0, b1)]
    ):
        ax = fig.add_subplot(1, 3, col + 1, projection="3d")
        for th, style, label in ((a, "o", "before"), (b, "^", "after")):
            P, _ = geometry(th)
            ax.scatter(*(1e3 * P.T), marker=style, s=50, label=label)
        ax.set_title(f"{name}: contacts before / after")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
        ax.legend()
    ax = fig.add_subplot(1, 3, 3)
    ax.plot(sh, "o-", label="sphere")
    ax.plot(bh, "^-", label="box")
    ax.set_xlabel("step")
    ax.set_ylabel("J* = Σ f_z over both load cases [N]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "refine_grasp.png"
    raise SystemExit(main(out, int(sys.argv[2]) if len(sys.argv) > 2 else 60))
