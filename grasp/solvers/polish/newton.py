"""The compiled Newton function of the polish: damped Newton steps on the masked KKT system.

One CasADi function per *key* (``Layout.key`` in ``block.py``: the contacts'
arm forms and tipping, the numbers of equilibrium rows, linear limits and extra unknowns,
whether the objective is quadratic, and which contacts transmit torsion), built on first
use and kept for the process; each thread evaluates it through its own buffer
(:func:`evaluator`). The numbers and the active-set pattern are inputs, so one function
serves every grasp and pattern of its key. The function builds the equilibrium rows ``E``
itself, once per call (:func:`equilibrium_rows`), from the raw grasp-map blocks ``G_i``,
``1/L`` and the torsion scaling ``ē``, and reads the block's local wrenches off its final
unknowns (:func:`wrench_entries`); the right-hand side ``d``, the linear limits (rows of
unit size), the objective and the per-contact constants come from ``block.py``
(:meth:`~grasp.solvers.polish.block.Block.write` puts them into the input buffer).

Unknowns ``u = (x, λ, ν, ω, ρ)``: the block's unknowns, the multipliers of the equilibrium
rows, of the friction limits ``q_i ≤ 0``, of the tipping limits ``r ≤ 0`` and of the linear
limits. With ``f = f_z`` (plus 1 where the contact is released, to keep the arm finite):

    q_i = f_x² + f_y² + t² (ē_i/e_i(f))² − μ_i² f²,
    r_x = u_x² − lim_x(f)²,   r_y = u_y² − lim_y(f)²   (tipping contacts),
    r_c = (coupling row c)/b,   c = 1 … 8                (tipping contacts),

the coupling rows of :meth:`Formulation.polish_coupling` at ``a(f)`` (the rectangle's
contact wrench cone: torsion against tipping);

``e_i`` and ``lim`` from the contact's formulation (:meth:`Formulation.polish_arm`,
:meth:`Formulation.polish_tipping`). The rows of ``F(u) = 0``: ``(1−R)∇L + R x`` (``R`` the
components held at zero), ``E x − d``, ``a q + (1−a) ν``, ``a_t r + (1−a_t) ω`` and
``a_c (C x − h) + (1−a_c) ρ``, with ``L = cᵀx + ½xᵀQx + λᵀ(Ex−d) + Σ ν a q + Σ ω a_t r +
ρᵀ a_c (Cx−h)``. Steps are damped so that pressed normal forces stay positive.
"""

from __future__ import annotations

import functools
import threading
from typing import NamedTuple

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from grasp.solvers.tolerances import BOUNDARY_FRACTION, PENALTY, STEPS_PER_CALL, STRONG_TOL

#: Coupling rows of a tipping contact (the rectangle's contact wrench cone's, theory §4-5:
#: :meth:`~grasp.solvers.formulations.base.Formulation.polish_coupling`).
COUPLING_ROWS = 8

#: Limits of a tipping contact: ``r_x``, ``r_y`` and the coupling rows.
TIP_ROWS = 2 + COUPLING_ROWS


class BlockKey(NamedTuple):
    """What fixes a block's compiled function (:attr:`grasp.solvers.polish.block.Layout.key`).

    Equal keys share one function (and one :class:`Evaluator` per thread).
    """

    laws: tuple  #: per contact ``(formulation, form, tipping)``
    m_eq: int  #: equilibrium rows (6 per load case)
    p: int  #: linear limit rows
    ne: int  #: extra unknowns (epigraph ``z`` or margin ``σ``)
    quad: bool  #: whether the objective is quadratic (joint effort, tipping)
    torsion: tuple[bool, ...]  #: per contact, whether it transmits ``m_z``


def offsets(laws: tuple) -> tuple[list[int], int, int]:
    """First unknown of each contact, the contacts' unknowns and the tipping contacts."""
    offs, n, nt = [], 0, 0
    for _, _, tipping in laws:
        offs.append(n)
        n += 6 if tipping else 4
        nt += bool(tipping)
    return offs, n, nt


def input_layout(key: BlockKey) -> list[tuple[str, int]]:
    """The packed input, in order: name and width."""
    laws, m_eq, p, ne, quad, _ = key
    k = len(laws)
    _, n, nt = offsets(laws)
    N = n + ne
    kc = 6 * k // m_eq  # contacts per load case
    return [
        ("x", N),
        ("G", 36 * kc),  # the grasp-map blocks G_i (kc × 6 × 6), row-major
        ("C", p * N),  # row-major
        ("h", p),
        ("Q", N * N if quad else 0),
        ("inv_L", 1),  # one over the length scale [1/m]
        ("zero", 1),  # 0: the entries of E that no unknown reaches
        ("d", m_eq),
        ("e_col", m_eq if ne else 0),  # E's column of the extra unknown (z: zero, σ: loads)
        ("c", N),
        ("mu", k),
        ("ebar", k),
        ("par", 3 * k),
        ("kappa", k),  # zero-force arm over ē (released contacts' dual cone)
        ("thr", 1),  # wrench entries below this are round-off (1e-15 of the check scale) [N]
        ("R", N),  # 1: unknown held at zero
        ("a", k),  # 1: friction limit active
        ("at", TIP_ROWS * nt),  # 1: tipping limit binding (x, y, coupling per tipping contact)
        ("ac", p),  # 1: linear limit binding
    ]


def columns(key: BlockKey) -> list[list[tuple[int, int, bool, bool]]]:
    """Per contact of the block: its unknowns' ``(column, wrench entry, ×b, ×ē)``.

    ``×b``: a tipping unknown (``m = b u``); ``×ē``: the torsion unknown (``m_z = ē t``).
    A point contact's torsion unknown reaches no wrench entry and is not listed.
    """
    laws, torsion = key[0], key[5]
    offs, _, _ = offsets(laws)
    out = []
    for j, ((_, _, tipping), off) in enumerate(zip(laws, offs, strict=True)):
        cols = [(off, 0, False, False), (off + 1, 1, False, False), (off + 2, 2, False, False)]
        if tipping:
            cols += [(off + 3, 3, True, False), (off + 4, 4, True, False)]
            cols.append((off + 5, 5, False, True))
        elif torsion[j]:
            cols.append((off + 3, 5, False, True))
        out.append(cols)
    return out


def wrench_entries(key: BlockKey, x: ca.SX, part: dict) -> ca.SX:
    """The block's local wrenches (6 per contact) of the unknowns ``x``.

    ``S0 (ē x)`` of ``block.py``, each entry one product: ``b u`` or ``ē t`` or the
    unknown itself; entries below the input ``thr`` are set to zero (Newton's round-off
    around exact zeros), entries no unknown reaches are zero.
    """
    eb, par, thr = part["ebar"], part["par"], part["thr"][0]
    out = [ca.SX(0.0)] * (6 * len(key[0]))
    for j, cols in enumerate(columns(key)):
        for col, w, tip, tors in cols:
            v = x[col]
            if tors:
                v = eb[j] * v
            if tip:
                v = par[3 * j + 2] * v
            out[6 * j + w] = ca.if_else(ca.fabs(v) < thr, 0.0, v)
    return ca.vertcat(*out)


def equilibrium_rows(key: BlockKey, part: dict) -> ca.SX:
    """The equilibrium rows ``E`` (m_eq × N) from the packed input's parts ``part``.

    Case ``c``'s rows read contact ``i``'s block ``G_i`` (moment rows times ``1/L``); an
    unknown's column is the wrench entry it scales, times ``b`` for a tipping unknown
    (``m = b u``) and ``ē`` for a torsion unknown (``m_z = ē t``), in that order, as
    :meth:`~grasp.solvers.polish.block.Layout.equilibrium` computes it in numpy (the same
    numbers bit for bit). Entries no unknown reaches are the input ``zero`` (so ``E`` is
    dense, as when it was an input of its own).
    """
    laws, m_eq, _, ne, _, _ = key
    _, n, _ = offsets(laws)
    N = n + ne
    kc = 6 * len(laws) // m_eq
    G, inv_L, zero = part["G"], part["inv_L"][0], part["zero"][0]
    eb, par = part["ebar"], part["par"]
    E = [[zero] * N for _ in range(m_eq)]
    for j, cols in enumerate(columns(key)):
        c, i = divmod(j, kc)
        for col, w, tip, tors in cols:
            for r in range(6):
                v = G[36 * i + 6 * r + w]
                if r >= 3:
                    v = v * inv_L
                if tip:
                    v = v * par[3 * j + 2]
                if tors:
                    v = v * eb[j]
                E[6 * c + r][col] = v
    if ne:
        for r in range(m_eq):
            E[r][N - 1] = part["e_col"][r]
    return ca.vertcat(*[ca.horzcat(*row) for row in E])


def output_layout(key: BlockKey) -> dict[str, tuple[int, int]]:
    """Where each output sits: name -> (start, width)."""
    laws, m_eq, p, ne, _, _ = key
    k = len(laws)
    _, n, nt = offsets(laws)
    N = n + ne
    M = m_eq + k + TIP_ROWS * nt + p
    widths = [
        ("x", N),
        ("y", M),
        ("errors", 5),  # stationarity, equilibrium, friction, tipping, linear rows
        ("sizes", k),
        ("over", k),
        ("gaps", k),
        ("tip_sizes", TIP_ROWS * nt),
        ("tip_over", TIP_ROWS * nt),
        ("row_sizes", p),
        ("row_over", p),
        ("test", N * N),  # H + ρ A_sᵀA_s (+ identity on held unknowns), row-major
        ("wrenches", 6 * k),  # the local wrenches of x (wrench_entries)
    ]
    out, at = {}, 0
    for name, w in widths:
        out[name] = (at, w)
        at += w
    return out


class _Sym:
    """The symbolic pieces of one key (shared by the functions :func:`newton_function` makes)."""

    def __init__(self, key: BlockKey) -> None:
        laws, m_eq, p, ne, quad, _ = key
        self.key = key
        k = len(laws)
        offs, n, nt = offsets(laws)
        N = n + ne
        self.k, self.N, self.nt, self.p, self.m_eq = k, N, nt, p, m_eq
        self.P = ca.SX.sym("P", sum(w for _, w in input_layout(key)))
        part, at = {}, 0
        for name, width in input_layout(key):
            part[name] = self.P[at : at + width]
            at += width
        self.part = part
        # E enters the Newton pieces as an input of its own (row-major), made once per call
        # from the packed input by :meth:`rows`
        self.E_in = ca.SX.sym("E", m_eq * N)
        self.E_built = equilibrium_rows(key, part)
        E = ca.reshape(self.E_in, N, m_eq).T
        C = ca.reshape(part["C"], N, p).T if p else ca.SX(0, N)
        self.R, a, at_, ac = part["R"], part["a"], part["at"], part["ac"]
        self.x = x = ca.SX.sym("x", N)
        self.y = y = ca.SX.sym("y", m_eq + k + TIP_ROWS * nt + p)
        J = ca.dot(part["c"], x)
        if quad:
            J = J + 0.5 * ca.dot(x, ca.reshape(part["Q"], N, N) @ x)
        self.J = J
        mu, eb, par, kap = part["mu"], part["ebar"], part["par"], part["kappa"]
        fz, qs, rs, lims, gaps_in = [], [], [], [], []
        pressed: list = []
        arm_rows: list = []
        self.arm = ca.SX.sym("arm", 4 * k)  # per contact ρ, ρ', ρ'' and the force they are at
        self.any_model = False
        for i, ((formulation, form, tipping), off) in enumerate(zip(laws, offs, strict=True)):
            f = x[off + 2] + self.R[off + 2]
            fz.append(f)
            pr = par[3 * i : 3 * i + 3]
            it = off + (5 if tipping else 3)
            # the arm enters as ρ = (ē/e(f))², through its value and first two derivatives
            # at the current point (inputs ``arm``: exact there, where F and its Jacobian are
            # evaluated); the arm's own expression (a 96-point Gauss rule for a Hertz
            # rectangle) then stays out of the KKT system's derivatives
            # (a cheap arm, like the power law's c f^γ, is written inline)
            if formulation.polish_arm_is_cheap:
                rho_i = (eb[i] / formulation.polish_arm(form, f, pr)) ** 2
                arm_rows += [0.0, 0.0, 0.0, 0.0]
            else:
                self.any_model = True
                # ρ = (ē/e)², ρ' = −2ē² e'/e³, ρ'' = 2ē² (3e'² − e e'')/e⁴
                e, e1, e2 = formulation.polish_arm_derivatives(form, f, pr)
                e_sq = e * e
                eb2 = eb[i] * eb[i]
                arm_rows += [
                    eb2 / e_sq,
                    -2.0 * eb2 * e1 / (e_sq * e),
                    2.0 * eb2 * (3.0 * e1 * e1 - e * e2) / (e_sq * e_sq),
                    f,
                ]
                r0, r1, r2, fc = (self.arm[4 * i + j] for j in range(4))
                dfc = f - fc
                rho_i = r0 + r1 * dfc + 0.5 * r2 * dfc * dfc
            qs.append(x[off] ** 2 + x[off + 1] ** 2 + x[it] ** 2 * rho_i - (mu[i] * f) ** 2)
            tip = None
            if tipping:
                lx, ly = formulation.polish_tipping(form, f, pr)
                rs += [x[off + 3] ** 2 - lx**2, x[off + 4] ** 2 - ly**2]
                # the coupling rows in the local wrench (m_x = b u_x, m_y = b u_y, m_z = ē t)
                bb = pr[2]
                w = (x[off], x[off + 1], f, bb * x[off + 3], bb * x[off + 4], eb[i] * x[it])
                coupling = formulation.polish_coupling(form, f, pr, mu[i], w)
                if len(coupling) != COUPLING_ROWS:
                    raise ValueError(f"{len(coupling)} coupling rows, {COUPLING_ROWS} expected")
                rs += coupling
                # two_lim = 2 lim scales a row to unit size: 1 for the rows in newtons
                lims += [lx, ly] + [0.5] * COUPLING_ROWS
                pressed += [1.0 - self.R[off + 2]] * TIP_ROWS
                tip = off + 3
            gaps_in.append((off, it, tip, i))
        self.arm_values = ca.vertcat(*arm_rows)
        self.fz = ca.vertcat(*fz)
        self.Rz = ca.vertcat(*[self.R[off + 2] for off in offs])
        q = ca.vertcat(*qs)
        r = ca.vertcat(*rs) if rs else ca.SX(0, 1)
        self.lims = ca.vertcat(*lims) if lims else ca.SX(0, 1)
        self.tip_pressed = ca.vertcat(*pressed) if pressed else ca.SX(0, 1)
        lam = y[:m_eq]
        nu = y[m_eq : m_eq + k]
        om = y[m_eq + k : m_eq + k + TIP_ROWS * nt]
        rho = y[m_eq + k + TIP_ROWS * nt :]
        eq = E @ x - part["d"]
        gap = C @ x - part["h"]
        L = J + ca.dot(lam, eq) + ca.dot(nu, a * q)
        if nt:
            L = L + ca.dot(om, at_ * r)
        if p:
            L = L + ca.dot(rho, ac * gap)
        self.grad = ca.gradient(L, x)
        free = 1.0 - self.R
        rows = [free * self.grad + self.R * x, eq, a * q + (1.0 - a) * nu]
        if nt:
            rows.append(at_ * r + (1.0 - at_) * om)
        if p:
            rows.append(ac * gap + (1.0 - ac) * rho)
        self.F = ca.vertcat(*rows)
        self.u = ca.vertcat(x, y)
        self.parts = (E, C, q, r, eq, gap, L, a, at_, ac, mu, kap, nu, om, rho)
        self.gaps_in = gaps_in
        self.lam = lam

    def kkt(self) -> ca.Function:
        jac = ca.jacobian(self.F, self.u)
        return ca.Function("kkt", [self.u, self.P, self.arm, self.E_in], [self.F, jac])

    def rows(self) -> ca.Function:
        """The equilibrium rows ``E`` (row-major) from the packed input."""
        return ca.Function("rows", [self.P], [ca.vec(self.E_built.T)])

    def arm_at(self) -> ca.Function:
        """The ``arm`` input at x: per contact ρ, ρ', ρ'' at its normal force, and the force."""
        return ca.Function("arm_at", [self.x, self.P], [self.arm_values])

    def init(self) -> ca.Function:
        """Least-squares multipliers at x: ``(BᵀB + reg, −Bᵀ(1−R)∇J)`` (solved outside)."""
        E, C, q, r, *_ = self.parts
        a, at_, ac = self.parts[7], self.parts[8], self.parts[9]
        free = 1.0 - self.R
        cols = [E.T, ca.jacobian(a * q, self.x).T]
        if self.nt:
            cols.append(ca.jacobian(at_ * r, self.x).T)
        if self.p:
            cols.append((ca.diag(ac) @ C).T)
        B = ca.diag(free) @ ca.horzcat(*cols)
        reg = [ca.DM.zeros(self.m_eq), 1.0 - a]
        if self.nt:
            reg.append(1.0 - at_)
        if self.p:
            reg.append(1.0 - ac)
        lhs = B.T @ B + ca.diag(ca.vertcat(*reg))
        rhs = -(B.T @ (free * ca.gradient(self.J, self.x)))
        return ca.Function("init", [self.x, self.P, self.arm, self.E_in], [lhs, rhs])

    def damp(self) -> ca.Function:
        """``u + α du``, pressed normal forces moving at most BOUNDARY_FRACTION to zero."""
        du = ca.SX.sym("du", self.u.shape[0])
        alpha = ca.SX(1.0)
        offs, _, _ = offsets(self.key[0])
        for off in offs:
            f, df = self.u[off + 2], du[off + 2]
            shrink = ca.logic_and(df < 0.0, self.R[off + 2] < 0.5)
            alpha = ca.fmin(
                alpha, ca.if_else(shrink, BOUNDARY_FRACTION * f / ca.fmax(-df, 1e-300), 1.0)
            )
        return ca.Function("damp", [self.u, du, self.P], [self.u + alpha * du])

    def final(self) -> ca.Function:
        """The checks at the end (:func:`output_layout`)."""
        E, C, q, r, eq, gap, L, a, at_, ac, mu, kap, nu, om, rho = self.parts
        R, free, x = self.R, 1.0 - self.R, self.x
        two_mu_f = 2.0 * mu * self.fz
        inactive = (1.0 - a) * (1.0 - self.Rz)
        g = self.grad
        gaps = []
        for off, it, tip, i in self.gaps_in:
            # a released contact's reduced cost in the dual cone of its feasible directions
            # at zero force: μ‖(z_x, z_y, κ z_t)‖ + |z_ux| ≤ z_z (z_uy free: |m_y| ≤ a f f)
            zt = kap[i] * g[it]
            s = mu[i] * ca.sqrt(g[off] ** 2 + g[off + 1] ** 2 + zt * zt) - g[off + 2]
            if tip is not None:
                s = s + ca.fabs(g[tip])
            gaps.append(s)
        errors = [
            ca.mmax(ca.fabs(free * g + R * x)),
            ca.mmax(ca.fabs(eq)) if self.m_eq else ca.SX(0.0),
            ca.mmax(ca.fabs(a * q / two_mu_f)),
        ]
        # the second-order test's rows: equilibrium and the strongly active limits
        sizes = a * nu * two_mu_f
        blocks_A = [E, ca.diag((sizes > STRONG_TOL) / two_mu_f) @ ca.jacobian(q, x)]
        outs = [x, self.y]
        tips: list = []
        if self.nt:
            two_lim = 2.0 * self.lims
            tip_pressed = self.tip_pressed
            t_sizes = at_ * om * two_lim
            errors.append(ca.mmax(ca.fabs(at_ * r / two_lim)))
            blocks_A.append(ca.diag((t_sizes > STRONG_TOL) / two_lim) @ ca.jacobian(r, x))
            tips = [t_sizes, (1.0 - at_) * tip_pressed * r / two_lim - at_]
        else:
            errors.append(ca.SX(0.0))
        rows: list = []
        if self.p:
            errors.append(ca.mmax(ca.fabs(ac * gap)))
            blocks_A.append(ca.diag(ac * rho > STRONG_TOL) @ C)
            rows = [ac * rho, (1.0 - ac) * gap - ac]
        else:
            errors.append(ca.SX(0.0))
        A = ca.vertcat(*blocks_A) @ ca.diag(free)
        H = ca.diag(free) @ ca.hessian(L, x)[0] @ ca.diag(free)
        test = H + PENALTY * ca.fmax(ca.mmax(ca.fabs(H)), 1e-300) * (A.T @ A) + ca.diag(R)
        body = [
            *outs,
            *errors,
            sizes,
            inactive * q / two_mu_f - (1.0 - inactive),
            self.Rz * ca.vertcat(*gaps) - (1.0 - self.Rz),
            *tips,
            *rows,
            ca.vec(ca.densify(test.T)),  # column by column of the transpose (Evaluator.test)
            wrench_entries(self.key, x, self.part),
        ]
        return ca.Function("final", [self.u, self.P, self.arm, self.E_in], [ca.vertcat(*body)])


@functools.lru_cache(maxsize=64)
def newton_function(key: BlockKey, steps: int = STEPS_PER_CALL) -> ca.Function:
    """Least-squares multipliers, then ``steps`` damped Newton steps, then the checks.

    One packed input (:func:`input_layout`), one packed output (:func:`output_layout`).
    """
    sym = _Sym(key)
    kkt, init, damp, final = sym.kkt(), sym.init(), sym.damp(), sym.final()
    N = sym.N
    PM = ca.MX.sym("P", sym.P.shape[0])
    if sym.any_model:
        arm_at = sym.arm_at()
    else:  # every arm inline: the input is unused

        def arm_at(x, P):
            return ca.DM.zeros(4 * sym.k)

    E = sym.rows()(PM)  # once per call
    x0 = PM[:N]
    lhs, rhs = init(x0, PM, arm_at(x0, PM), E)
    uu = ca.vertcat(x0, ca.solve(lhs, rhs, "qr"))
    for _ in range(steps):
        Fv, Jv = kkt(uu, PM, arm_at(uu[:N], PM), E)
        uu = damp(uu, -ca.solve(Jv, Fv, "qr"), PM)
    return ca.Function("polish_newton", [PM], [final(uu, PM, arm_at(uu[:N], PM), E)])


class Evaluator:
    """A buffer-bound call of the compiled function (one per thread and key)."""

    def __init__(self, key: BlockKey) -> None:
        fn = newton_function(key)
        self.inp = np.zeros(fn.size1_in(0))
        self._out = np.zeros(fn.size1_out(0))
        self._buf, self._trigger = fn.buffer()
        self._buf.set_arg(0, memoryview(self.inp))
        self._buf.set_res(0, memoryview(self._out))
        self.at: dict[str, tuple[int, int]] = {}
        pos = 0
        for name, width in input_layout(key):
            self.at[name] = (pos, width)
            pos += width
        self.out_at = output_layout(key)
        p, N = key[2], self.at["x"][1]
        #: Views of the input: the grasp maps (kc, 6, 6), the linear limits (p × N, p),
        #: the quadratic objective (N × N) and the per-block numbers from ``inv_L`` to
        #: ``thr`` (contiguous in :func:`input_layout`).
        self.G = self._view("G").reshape(-1, 6, 6)
        self.C, self.h = self._view("C").reshape(p, N), self._view("h")
        self.Q = self._view("Q").reshape(N, N) if self.at["Q"][1] else None
        end = self.at["thr"]
        self.numbers = self.inp[self.at["inv_L"][0] : end[0] + end[1]]
        self._pattern = self.at["R"][0]  # R, a, at, ac: the last inputs
        #: The numbers from ``inv_L`` on and the masks after them (a view to the end).
        self.tail = self.inp[self.at["inv_L"][0] :]
        #: Where the checks of the packed output begin and the second-order test starts.
        self.test_at = self.out_at["test"][0]
        #: The unknowns' input, the packed output before the second-order test and that
        #: test's matrix (N × N; the output is its transpose column by column, so this
        #: Fortran-order view is the transpose, as LAPACK reads it in place) (views).
        self.x, self.head = self._view("x"), self._out[: self.test_at]
        self.test = self._out[self.test_at : self.test_at + N * N].reshape(N, N).T
        w_at, w_n = self.out_at["wrenches"]
        self.wrenches = self._out[w_at : w_at + w_n]
        #: Where the KKT errors start in the packed output.
        self.errors_at = self.out_at["errors"][0]
        #: The active-set checks in the order they are tried, non-empty ones only:
        #: ``(start, stop, pattern attribute, new value, negative)``; ``negative``: a
        #: multiplier's size (a negative one frees its limit), else a limit's violation (a
        #: positive one makes it bind).
        self.checks: list[tuple[int, int, str, object, bool]] = []
        for name, attr, value, negative in (
            ("sizes", "state", 2, True),
            ("tip_sizes", "tips", False, True),
            ("row_sizes", "rows", False, True),
            ("over", "state", 1, False),
            ("tip_over", "tips", True, False),
            ("row_over", "rows", True, False),
        ):
            at, n = self.out_at[name]
            if n:
                self.checks.append((at, at + n, attr, value, negative))
        at, n = self.out_at["gaps"]
        #: The released contacts' dual-cone gaps in the packed output (start, stop).
        self.gaps_at = (at, at + n)

    def _view(self, name: str) -> NDArray[np.float64]:
        a, w = self.at[name]
        return self.inp[a : a + w]

    def set_pattern(self, values: list) -> None:
        """Write the masks ``R``, ``a``, ``at``, ``ac`` (the last inputs) in one copy."""
        self.inp[self._pattern :] = values

    def run(self) -> NDArray[np.float64]:
        """Evaluate at the current input; the packed output (owned by this evaluator).

        NaN where the evaluation failed (a singular KKT matrix: CasADi's QR refuses it and
        leaves the output as it was).
        """
        self._trigger()
        if self._buf.ret() != 0:
            self._out[:] = np.nan
        return self._out


_local = threading.local()


def evaluator(key: BlockKey) -> Evaluator:
    """The calling thread's evaluator for ``key``."""
    table = getattr(_local, "table", None)
    if table is None:
        table = _local.table = {}
    ev = table.get(key)
    if ev is None:
        ev = table[key] = Evaluator(key)
    return ev
