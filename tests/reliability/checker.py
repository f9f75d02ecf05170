"""An independent check of grip-force answers (issue 16): an NLP from several starts.

Nothing here uses the library's solvers or its residual code: the exact constraints are
written again from THEORY §4-6 (point contact ``‖f_t‖ ≤ μ f_z``; fixed patch
``‖(f_t, m_z/e)‖ ≤ μ f_z``; power-law patch with ``e(f_z) = c_k c f_z^γ``; hemicylinder
with ``e = b · ratio(a(f_z)/b)`` from a quadrature of its own (:func:`rectangle_ratio`)
and the tipping limits ``|m_x| ≤ b f_z``, ``|m_y| ≤ a(f_z) f_z``, and the coupling rows of
the rectangle's contact wrench cone, written here from Caron, Pham & Nakamura 2015:
:func:`coupling`), with the grasp map built from the contact points and frames, and solved
as a smooth nonlinear program by IPOPT through CasADi with exact derivatives (or scipy's
SLSQP, :data:`ENGINE`), from several starts. The library's default methods (Clarabel
conic programs, Newton polish) are not used; its ``"ipopt"`` method is a different
formulation and is not called.
Variables are scaled by the load's force scale F (torsion by F·e(F)) so that a load of
1e-3 N and one of 1e3 N are the same program numerically.

:func:`classify` sorts one answer of the library into

- ``"ok"``: optimal and independently feasible and locally optimal, or infeasible and no
  start finds a feasible point;
- ``"false_optimal"``: reported optimal, but the point violates the exact model or the
  equilibrium beyond the relative tolerance, or a local solve started at it finds a point
  lower by more than ``OPT_RTOL``;
- ``"false_infeasible"``: reported infeasible, but a feasible point was found;
- ``"failed"``: any other status (``"failed"``; ``"feasible"`` is counted apart).

``better_elsewhere`` is set when a random start reaches a lower local optimum (the exact
problem is not convex: the library's certificate is a local one, and this is reported,
not counted as an error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

#: The library's promise: infeasible means no point with power-law forces up to this
#: multiple of the force scale (at least 1 N). Written here, not imported.
FORCE_CAP_RATIO = 1e6

#: The NLP solver of the checks: ``"ipopt"`` (CasADi, exact derivatives: fast) or
#: ``"slsqp"`` (scipy); both on the constraints written here.
ENGINE = "ipopt"

#: Relative tolerance of the independent feasibility test (of the force scale).
FEAS_RTOL = 1e-6

#: A local solve from the reported optimum that lowers it by more than this fraction
#: (plus an absolute ``1e-9 F``) makes it a false optimum.
OPT_RTOL = 1e-4


def _ratio_quadrature(s: float) -> float:
    """``m_max / (μ N b)`` of the rectangle |x| ≤ s b, |y| ≤ b under Hertz pressure.

    From the definition: pressure ``∝ √(1 − x²/a²)`` across, uniform along; ``x = a sin θ``
    removes the square root, the moment arm ``√(x² + y²)`` is integrated numerically in y
    (no closed form of the library is used). ``N ∝ π a b``.
    """
    from scipy.integrate import quad

    def strip(th: float) -> float:
        x = s * math.sin(th)
        inner, _ = quad(lambda y: math.sqrt(x * x + y * y), 0.0, 1.0, epsabs=1e-14)
        return 2.0 * math.cos(th) ** 2 * inner

    top, _ = quad(strip, 0.0, math.pi / 2, epsabs=1e-13, limit=200)
    return 2.0 * top / math.pi  # ∫∫ p r dA / (N b), N ∝ π a b


#: log10 of a/b on which the hemicylinder ratio is tabulated (below: the slender limit).
_RATIO_LOG_S = np.linspace(-4.0, 4.0, 321)
_RATIO_TABLE: dict = {}


def _ratio_table():
    if not _RATIO_TABLE:
        import casadi as ca
        from scipy.interpolate import CubicSpline

        vals = np.log([_ratio_quadrature(10.0**v) for v in _RATIO_LOG_S])
        _RATIO_TABLE["np"] = CubicSpline(_RATIO_LOG_S, vals)
        _RATIO_TABLE["ca"] = ca.interpolant("ratio", "bspline", [_RATIO_LOG_S], vals)
    return _RATIO_TABLE


def rectangle_ratio(s: float) -> float:
    """``e / b`` of a hemicylinder patch of half-width ``a = s b`` (Hertz), tabulated."""
    if s <= 0.0:
        return 0.5
    v = min(max(math.log10(s), _RATIO_LOG_S[0]), _RATIO_LOG_S[-1])
    return float(math.exp(_ratio_table()["np"](v)))


def coupling(w, a: float, b: float, mu: float) -> float:
    """Largest of the 8 coupling rows of a ``2a × 2b`` rectangle's contact wrench cone [N·m].

    With pyramids at the corners (Caron, Pham & Nakamura, ICRA 2015): ``m_z`` lies in
    ``[−μ(a+b) f_z + |b f_x − μ m_x| + |a f_y − μ m_y|, μ(a+b) f_z − |b f_x + μ m_x| −
    |a f_y + μ m_y|]``; ≤ 0 inside. ``w`` = ``(f_x, f_y, f_z, m_x, m_y, m_z)`` in the
    contact frame (x across the width a, y along the length b).
    """
    fx, fy, fz, mx, my, mz = (float(v) for v in w)
    lo = -mu * (a + b) * fz + abs(b * fx - mu * mx) + abs(a * fy - mu * my)
    hi = mu * (a + b) * fz - abs(b * fx + mu * mx) - abs(a * fy + mu * my)
    return max(lo - mz, mz - hi)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass
class _Contact:
    kind: str  # "point", "fixed", "power", "cyl"
    mu: float
    arm: float  # fixed: e [m]; power: c_k c [m N^-γ]; cyl: c of a = c f^γ [m N^-γ]
    gamma: float
    lo: float
    hi: float | None
    cols: slice  # its variables
    b: float = 0.0  # cyl: half-length [m]

    def e(self, fz: float) -> float:
        """Torsion arm [m] at normal force ``fz`` [N] (power law or hemicylinder)."""
        if self.kind == "fixed":
            return self.arm
        if self.kind == "power":
            return self.arm * fz**self.gamma
        return self.b * rectangle_ratio(self.arm * fz**self.gamma / self.b)


class Independent:
    """The exact problem as an NLP in scaled variables (module docstring).

    Args:
        problem: A :class:`grasp.grasping.problem.GraspProblem` (one load case, no hand);
            only its data are read (points, frames, friction, fingertip laws, bounds,
            budget, load, objective).
    """

    def __init__(self, problem) -> None:
        if problem.n_cases != 1 or problem.has_hand:
            raise ValueError("the independent checker handles one load case without a hand")
        self.problem = problem
        o = np.asarray(problem.origin_world, float)
        w = np.asarray(problem.external_wrenches[0], float)
        pts = [np.asarray(c.point_world, float) for c in problem.contacts]
        self.L = max(max(float(np.linalg.norm(p - o)) for p in pts), 1e-3)
        self.F = max(float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:])) / self.L)
        if self.F == 0.0:
            self.F = 1.0
        self.w = w
        self.contacts: list[_Contact] = []
        cols = []  # (6, d) columns of each contact in the scaled equilibrium rows
        n = 0
        for c, p in zip(problem.contacts, pts, strict=True):
            m = c.wrench_model
            R = np.asarray(c.frame_world, float)
            lo, hi = c.normal_force_bounds
            # the data of each model, read from the fingertip (not from the solver code)
            b = 0.0
            if m.name == "point":
                kind, arm, gam, d = "point", 0.0, 0.0, 3
            elif m.name == "hemicylinder":
                tip = c.fingertip
                kind, arm, gam, d = "cyl", tip.law.c, tip.gamma, 6
                b = 0.5 * tip.length
            elif m.name == "power_law":
                tip = c.fingertip
                kind, arm, gam, d = "power", tip.torsion_coefficient * tip.law.c, tip.gamma, 4
            elif m.name == "fixed_patch":
                kind = "fixed"
                arm = float(c.fingertip.torsion_arm(c.patch_force))
                gam, d = 0.0, 4
            else:
                raise ValueError(f"model {m.name!r} is not covered by the checker")
            self.contacts.append(_Contact(kind, c.friction, arm, gam, lo, hi, slice(n, n + d), b))
            G = np.zeros((6, d))
            G[:3, :3] = R  # world force
            G[3:, :3] = _skew(p - o) @ R
            if d == 4:
                G[3:, 3] = R[:, 2] * self._torsion_unit(self.contacts[-1])
            elif d == 6:  # m_x, m_y in units of F b, m_z in units of F e(F)
                G[3:, 3] = R[:, 0] * b
                G[3:, 4] = R[:, 1] * b
                G[3:, 5] = R[:, 2] * self._torsion_unit(self.contacts[-1])
            G[:3] *= self.F
            G[3:] *= self.F / self.L
            cols.append(G)
            n += d
        self.n = n
        self.A = np.hstack(cols)  # scaled: A y + w_s = 0
        self.ws = np.concatenate([w[:3], w[3:] / self.L])
        self.fz = np.array([c.cols.start + 2 for c in self.contacts])
        self.minmax = problem.objective == "min_max_normal_force"
        self._solvers: dict = {}
        self.budget = problem.normal_force_budget
        if problem.objective not in ("min_normal_force", "min_max_normal_force"):
            raise ValueError(f"objective {problem.objective!r} is not covered by the checker")

    def _torsion_unit(self, c: _Contact) -> float:
        """m_z = F · unit · y_m [N·m]: e for a fixed patch, e(F) for a patch that grows."""
        return c.e(self.F)

    def _tz(self, c: _Contact) -> int:
        """Offset of the torsion variable in a contact's columns."""
        return 5 if c.kind == "cyl" else 3

    # --- the exact constraints, scaled by F ---------------------------------------------

    def cone(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cone values ``(μ f_z)² − ‖f_t‖² − (m_z/e)²`` over F², and their Jacobian."""
        g = np.zeros(len(self.contacts))
        J = np.zeros((len(self.contacts), self.n))
        for i, c in enumerate(self.contacts):
            s = c.cols.start
            fx, fy, fz = y[s], y[s + 1], y[s + 2]
            g[i] = (c.mu * fz) ** 2 - fx * fx - fy * fy
            J[i, s : s + 3] = (-2.0 * fx, -2.0 * fy, 2.0 * c.mu**2 * fz)
            if c.kind == "fixed":
                t = y[s + 3]
                g[i] -= t * t
                J[i, s + 3] = -2.0 * t
            elif c.kind == "power":
                t = y[s + 3]
                z = max(fz, 1e-300)
                r = z ** (-2.0 * c.gamma)  # (e(F)/e(f_z))²
                g[i] -= t * t * r
                J[i, s + 3] = -2.0 * t * r
                J[i, s + 2] += 2.0 * c.gamma * t * t * r / z
            elif c.kind == "cyl":
                raise NotImplementedError("hemicylinders are checked with ENGINE = 'ipopt'")
        return g, J

    def violation(self, W: np.ndarray) -> float:
        """Worst exact violation of local wrenches ``W`` (k, 6) [N], relative to the scale.

        Equilibrium (forces, moments over L), cones, stray moments, bounds and budget,
        divided by ``max(F, largest |f_z|)``.
        """
        W = np.asarray(W, float).reshape(len(self.contacts), 6)
        scale = max(self.F, float(np.max(np.abs(W[:, 2]))))
        o = np.asarray(self.problem.origin_world, float)
        total = self.w.copy()
        worst = 0.0
        for c, con, w in zip(self.problem.contacts, self.contacts, W, strict=True):
            R = np.asarray(c.frame_world, float)
            f = R @ w[:3]
            total[:3] += f
            total[3:] += np.cross(np.asarray(c.point_world, float) - o, f) + R @ w[3:]
            fz = w[2]
            ft = math.hypot(w[0], w[1])
            if con.kind == "point":
                v = max(ft - con.mu * fz, abs(w[3]) / 1e-3, abs(w[4]) / 1e-3, abs(w[5]) / 1e-3)
            elif con.kind == "cyl":
                a = con.arm * max(fz, 0.0) ** con.gamma
                e = con.e(max(fz, 0.0))
                tz = w[5] / e if e > 0.0 else (0.0 if w[5] == 0.0 else math.inf)
                v = max(
                    math.sqrt(ft * ft + tz * tz) - con.mu * fz,
                    (abs(w[3]) - con.b * fz) / con.b,
                    (abs(w[4]) - a * fz) / con.b,
                    coupling(w, a, con.b, con.mu) / con.b,
                )
            else:
                e = con.arm if con.kind == "fixed" else con.arm * max(fz, 0.0) ** con.gamma
                if e > 0.0:
                    tz = w[5] / e
                else:
                    tz = 0.0 if w[5] == 0.0 else math.inf
                v = max(math.sqrt(ft * ft + tz * tz) - con.mu * fz, abs(w[3]) / 1e-3)
                v = max(v, abs(w[4]) / 1e-3)
            v = max(v, -fz, con.lo - fz, (fz - con.hi) if con.hi is not None else 0.0)
            worst = max(worst, v)
        worst = max(
            worst, float(np.linalg.norm(total[:3])), float(np.linalg.norm(total[3:])) / self.L
        )
        if self.budget is not None:
            worst = max(worst, float(W[:, 2].sum()) - self.budget)
        return worst / scale if math.isfinite(worst) else math.inf

    def wrenches(self, y: np.ndarray) -> np.ndarray:
        """Local wrenches (k, 6) [N, N·m] of scaled variables ``y``."""
        W = np.zeros((len(self.contacts), 6))
        for i, c in enumerate(self.contacts):
            s = c.cols.start
            W[i, :3] = self.F * y[s : s + 3]
            if c.kind == "cyl":
                W[i, 3:5] = self.F * c.b * y[s + 3 : s + 5]
            if c.kind != "point":
                W[i, 5] = self.F * self._torsion_unit(c) * y[s + self._tz(c)]
        return W

    def scaled(self, W: np.ndarray) -> np.ndarray:
        """Scaled variables of local wrenches ``W`` (k, 6)."""
        y = np.zeros(self.n + (1 if self.minmax else 0))
        for i, c in enumerate(self.contacts):
            s = c.cols.start
            y[s : s + 3] = W[i, :3] / self.F
            if c.kind == "cyl":
                y[s + 3 : s + 5] = W[i, 3:5] / (self.F * c.b)
            if c.kind != "point":
                y[s + self._tz(c)] = W[i, 5] / (self.F * self._torsion_unit(c))
        if self.minmax:
            y[-1] = float(np.max(y[self.fz]))
        return y

    def objective(self, W: np.ndarray) -> float:
        """The problem's objective [N] at local wrenches ``W``."""
        fz = np.asarray(W)[:, 2]
        return float(np.max(fz) if self.minmax else np.sum(fz))

    # --- the NLP ----------------------------------------------------------------------

    def _bounds(self) -> list[tuple]:
        b: list[tuple] = [(None, None)] * self.n
        # the library's certificates consider power-law forces up to 1e6 times the force
        # scale (at least 1 N): search the same domain
        cap = FORCE_CAP_RATIO * max(self.F, 1.0) / self.F
        for c in self.contacts:
            lo = max(c.lo / self.F, 1e-12)
            hi = None if c.hi is None else c.hi / self.F
            if c.kind == "power":
                hi = cap if hi is None else min(hi, cap)
            b[c.cols.start + 2] = (lo, hi)
        if self.minmax:
            b.append((0.0, None))
        return b

    def _constraints(self, phase_one: bool) -> list[dict]:
        nz = self.n + (1 if self.minmax else 0)

        def pad(J):
            return np.hstack([J, np.zeros((J.shape[0], nz - self.n))]) if nz > self.n else J

        cons = [
            {
                "type": "ineq",
                "fun": lambda y: self.cone(y[: self.n])[0],
                "jac": lambda y: pad(self.cone(y[: self.n])[1]),
            }
        ]
        if not phase_one:
            A = pad(self.A)
            cons.append({"type": "eq", "fun": lambda y: A @ y + self.ws, "jac": lambda y: A})
        if self.budget is not None:
            row = np.zeros(nz)
            row[self.fz] = -1.0
            b = self.budget / self.F
            cons.append({"type": "ineq", "fun": lambda y: b + row @ y, "jac": lambda y: row})
        if self.minmax:
            rows = np.zeros((len(self.fz), nz))
            rows[np.arange(len(self.fz)), self.fz] = -1.0
            rows[:, -1] = 1.0
            cons.append({"type": "ineq", "fun": lambda y: rows @ y, "jac": lambda y: rows})
        return cons

    def _ipopt(self, phase_one: bool):
        """IPOPT (CasADi) on the same constraints, built once per problem and kind.

        Power-law cones in the product form ``((μ f_z)² − ‖f_t‖²) (f_z)^(2γ) ≥ t²``
        (equivalent for ``f_z > 0``, bounded near zero force).
        """
        key = "p1" if phase_one else "nlp"
        if key in self._solvers:
            return self._solvers[key]
        import casadi as ca

        nz = self.n + (1 if self.minmax else 0)
        y = ca.SX.sym("y", nz)
        g, lbg, ubg = [], [], []
        for c in self.contacts:
            s = c.cols.start
            fx, fy, fz = y[s], y[s + 1], y[s + 2]
            room = (c.mu * fz) ** 2 - fx * fx - fy * fy
            if c.kind == "point":
                g.append(room)
            elif c.kind == "fixed":
                g.append(room - y[s + 3] ** 2)
            elif c.kind == "power":
                g.append(room * ca.fmax(fz, 1e-12) ** (2.0 * c.gamma) - y[s + 3] ** 2)
            else:  # hemicylinder: product form with e(f) / e(F), then the tipping rows
                z = ca.fmax(fz, 1e-12)
                a = c.arm * (self.F * z) ** c.gamma
                lg = ca.log10(a / c.b)
                lg = ca.fmin(ca.fmax(lg, _RATIO_LOG_S[0]), _RATIO_LOG_S[-1])
                rel = c.b * ca.exp(_ratio_table()["ca"](lg)) / self._torsion_unit(c)
                g.append(room * rel**2 - y[s + 5] ** 2)
                lbg.append(0.0)
                ubg.append(ca.inf)
                for sign in (1.0, -1.0):
                    g += [fz - sign * y[s + 3], (a / c.b) * fz - sign * y[s + 4]]
                    lbg += [0.0, 0.0]
                    ubg += [ca.inf, ca.inf]
                # the coupling rows (coupling()), over F b: m_x, m_y in F b, m_z in F e(F)
                fx_, mx, my = y[s], y[s + 3], y[s + 4]
                mz = y[s + 5] * self._torsion_unit(c) / c.b
                s_ab = a / c.b
                cap = c.mu * (s_ab + 1.0) * fz
                for s1 in (1.0, -1.0):
                    for s2 in (1.0, -1.0):
                        lo = s1 * (fx_ - c.mu * mx) + s2 * (s_ab * fy - c.mu * my) - mz
                        hi = mz + s1 * (fx_ + c.mu * mx) + s2 * (s_ab * fy + c.mu * my)
                        g += [cap - lo, cap - hi]
                        lbg += [0.0, 0.0]
                        ubg += [ca.inf, ca.inf]
                continue
            lbg.append(0.0)
            ubg.append(ca.inf)
        A = ca.DM(self.A)
        eq = ca.mtimes(A, y[: self.n]) + ca.DM(self.ws)
        if phase_one:
            f = ca.sumsqr(eq)
        else:
            g += [eq[r] for r in range(6)]
            lbg += [0.0] * 6
            ubg += [0.0] * 6
            f = y[-1] if self.minmax else ca.sum1(y[self.fz.tolist()])
        if self.budget is not None:
            g.append(ca.sum1(y[self.fz.tolist()]))
            lbg.append(-ca.inf)
            ubg.append(self.budget / self.F)
        if self.minmax:
            for j in self.fz.tolist():
                g.append(y[-1] - y[j])
                lbg.append(0.0)
                ubg.append(ca.inf)
        opts = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-11,
            "ipopt.max_iter": 300,
            "ipopt.bound_relax_factor": 0.0,
        }
        nlp = ca.nlpsol(key, "ipopt", {"x": y, "f": f, "g": ca.vertcat(*g)}, opts)
        b = self._bounds()
        lbx = [-ca.inf if lo is None else lo for lo, _ in b]
        ubx = [ca.inf if hi is None else hi for _, hi in b]
        self._solvers[key] = (nlp, lbx, ubx, lbg, ubg)
        return self._solvers[key]

    def _run_ipopt(self, y0: np.ndarray, phase_one: bool) -> np.ndarray:
        nlp, lbx, ubx, lbg, ubg = self._ipopt(phase_one)
        y0 = np.clip(y0, [(-np.inf if v is None else v) for v in lbx], None)
        out = nlp(x0=y0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        return np.asarray(out["x"]).ravel()

    def local(self, y0: np.ndarray) -> tuple[np.ndarray, float] | None:
        """IPOPT on the exact problem from ``y0``: (wrenches, objective) if feasible."""
        if ENGINE == "ipopt":
            W = self.wrenches(self._run_ipopt(y0, False)[: self.n])
            if self.violation(W) > FEAS_RTOL:
                return None
            return W, self.objective(W)
        return self.local_slsqp(y0)

    def local_slsqp(self, y0: np.ndarray) -> tuple[np.ndarray, float] | None:
        """SLSQP on the exact problem from ``y0``: (wrenches, objective) if feasible."""
        nz = self.n + (1 if self.minmax else 0)
        q = np.zeros(nz)
        if self.minmax:
            q[-1] = 1.0
        else:
            q[self.fz] = 1.0
        res = minimize(
            lambda y: float(q @ y),
            y0,
            jac=lambda y: q,
            method="SLSQP",
            bounds=self._bounds(),
            constraints=self._constraints(False),
            options={"maxiter": 100, "ftol": 1e-10},
        )
        W = self.wrenches(res.x[: self.n])
        if self.violation(W) > FEAS_RTOL:
            return None
        return W, self.objective(W)

    def phase_one(self, y0: np.ndarray) -> tuple[np.ndarray, float]:
        """Least equilibrium error ‖A y + w‖² under the cones: (wrenches, violation)."""
        if ENGINE == "ipopt":
            W = self.wrenches(self._run_ipopt(y0, True)[: self.n])
            return W, self.violation(W)
        return self.phase_one_slsqp(y0)

    def phase_one_slsqp(self, y0: np.ndarray) -> tuple[np.ndarray, float]:
        """:meth:`phase_one` by SLSQP."""
        A = np.hstack([self.A, np.zeros((6, 1))]) if self.minmax else self.A
        res = minimize(
            lambda y: float(np.sum((A @ y + self.ws) ** 2)),
            y0,
            jac=lambda y: 2.0 * A.T @ (A @ y + self.ws),
            method="SLSQP",
            bounds=self._bounds(),
            constraints=self._constraints(True),
            options={"maxiter": 100, "ftol": 1e-16},
        )
        W = self.wrenches(res.x[: self.n])
        return W, self.violation(W)

    def start(self, rng: np.random.Generator) -> np.ndarray:
        """A random scaled start with positive normal forces inside the cones."""
        y = np.zeros(self.n + (1 if self.minmax else 0))
        for c in self.contacts:
            s = c.cols.start
            fz = 10.0 ** rng.uniform(-1.0, 1.0)
            if c.hi is not None:
                fz = min(fz, c.hi / self.F)
            fz = max(fz, c.lo / self.F)
            y[s + 2] = fz
            y[s : s + 2] = 0.3 * c.mu * fz * rng.uniform(-1.0, 1.0, size=2)
            if c.kind != "point":
                y[s + self._tz(c)] = 0.3 * c.mu * fz * rng.uniform(-1.0, 1.0)
        if self.minmax:
            y[-1] = float(np.max(y[self.fz]))
        return y

    def find_feasible(self, rng: np.random.Generator, starts: int) -> np.ndarray | None:
        """Wrenches of a feasible point found by phase one from ``starts`` starts, or None."""
        for _ in range(starts):
            W, v = self.phase_one(self.start(rng))
            if v <= FEAS_RTOL:
                return W
        return None

    def best(self, rng: np.random.Generator, starts: int) -> tuple[np.ndarray, float] | None:
        """The best local optimum over ``starts`` random starts."""
        out = None
        for _ in range(starts):
            got = self.local(self.start(rng))
            if got is not None and (out is None or got[1] < out[1]):
                out = got
        return out


@dataclass
class Verdict:
    """How one answer fared (module docstring)."""

    kind: str
    status: str
    detail: str = ""
    better_elsewhere: float | None = None  # relative gain of a random start's optimum


def classify(
    problem, solution, *, seed: int = 0, starts: int = 2, explore: bool = False
) -> Verdict:
    """Check ``solution`` of ``problem`` independently (module docstring).

    ``starts`` random starts look for a feasible point of an infeasible or failed answer;
    with ``explore``, as many look for a lower local optimum of a non-convex optimal one.
    """
    rng = np.random.default_rng(seed)
    nlp = Independent(problem)
    status = solution.status
    if status == "optimal":
        W = np.asarray(solution.wrenches_local[0], float)
        v = nlp.violation(W)
        if not v <= FEAS_RTOL:
            return Verdict("false_optimal", status, f"relative violation {v:.3g}")
        obj = nlp.objective(W)
        y0 = nlp.scaled(W)
        y0[nlp.fz] *= 1.0 + 1e-6
        got = nlp.local(y0)
        if got is not None and got[1] < obj - OPT_RTOL * abs(obj) - 1e-9 * nlp.F:
            return Verdict(
                "false_optimal", status, f"a local solve from it reaches {got[1]:.9g} < {obj:.9g}"
            )
        better = nlp.best(rng, starts) if explore and not problem.convex else None
        gain = None
        if better is not None and better[1] < obj - OPT_RTOL * abs(obj) - 1e-9 * nlp.F:
            gain = (obj - better[1]) / abs(obj)
        return Verdict("ok", status, better_elsewhere=gain)
    if status == "infeasible":
        W = nlp.find_feasible(rng, starts)
        if W is not None:
            return Verdict("false_infeasible", status, f"feasible point, f_z = {W[:, 2]}")
        return Verdict("ok", status)
    W = nlp.find_feasible(rng, starts)
    return Verdict("failed", status, f"{solution.message}; feasible point found: {W is not None}")
