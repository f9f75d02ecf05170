"""The active-set loop of the polish: guess, Newton, certify or correct (package docstring)."""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from grasp.solvers.polish.block import Block
from grasp.solvers.polish.newton import TIP_ROWS, Evaluator, evaluator
from grasp.solvers.tolerances import (
    ACTIVE_GUESS,
    DIVERGED,
    MAX_CALLS,
    MAX_ROUNDS,
    MAX_TOTAL_CALLS,
    MULTIPLIER_TOL,
    NEWTON_TOL,
    RELEASE_FRACTION,
    STEPS_PER_CALL,
    TIPPING_Y_GUESS,
)


class ContactState(IntEnum):
    """A contact's state in the active set (plain ints inside the loop, these values)."""

    RELEASED = 0  #: zero wrench
    ACTIVE = 1  #: on its limit surface
    INACTIVE = 2  #: pressed, strictly inside its limit surface


class BlockResult(NamedTuple):
    """What :func:`polish_block` returns for a certified block."""

    x: list[float]  #: the unknowns (block scaling)
    newton_steps: int  #: Newton steps taken
    rounds: int  #: active-set rounds
    residual: float  #: KKT residual in force units [N]
    state: list[int]  #: per contact of the block, a :class:`ContactState` value
    wrenches: NDArray[np.float64]  #: the block's local wrenches [N, N·m]


class _Pattern:
    """The active-set guess: contact states (:class:`ContactState`), binding flags.

    Every pressed contact starts active (on the benchmark's grasps and the bundled problems
    this certifies more solves, for every objective, than a guess from the start's
    utilisation: the frozen patch's arm is not the exact one); a tipping limit binds when
    the start is within :data:`ACTIVE_GUESS` of it (an ``m_y`` limit: uses
    :data:`TIPPING_Y_GUESS` of it), a linear limit when its slack is below
    1e-6 of the force scale. The guess also makes the first round's masks (:attr:`values`,
    :func:`_round_masks` as for every round) and unknowns :attr:`x` (the start, held
    unknowns zero).
    """

    def __init__(self, blk: Block) -> None:
        self.x = x = list(blk.x0_list)
        lay = blk.layout
        cut = RELEASE_FRACTION * blk.top
        fz_at, offsets = lay.fz_at, blk.offsets
        fz = x[fz_at] if fz_at is not None else [x[off + 2] for off in offsets]
        # finite forces (the block's top is): a contact at or below the cut is released
        self.state = state = [0 if f <= cut else 1 for f in fz]
        self.tips = tips = []
        if lay.tips:  # per tipping contact, released: not binding
            for j, (cl, off, st, e) in enumerate(
                zip(blk.laws, offsets, state, blk.ebar, strict=True)
            ):
                if cl.law.tipping:
                    flags = self._tipping(cl, x, off, e) if st else (False,) * TIP_ROWS
                    tips += flags
                    if any(flags[2:]) and _utilisation(cl, x, off, e) < 1.0 - ACTIVE_GUESS:
                        # on a coupling row and inside its limit surface: pressing on the
                        # surface as well would ask for one limit more than the point has
                        state[j] = 2
        R, active = _round_masks(blk, state, x)
        self.rows: list[bool] = []
        if blk.h.shape[0]:
            slack = blk.h - blk.C @ blk.x0
            self.rows = (slack <= 1e-6 * blk.check_scale).tolist()
        #: The first round's masks ``R``, ``a``, ``at``, ``ac`` (the compiled function's
        #: last inputs).
        self.values = [*R, *active, *self.tips, *self.rows]

    def key(self) -> tuple:
        return (tuple(self.state), tuple(self.tips), tuple(self.rows))

    @staticmethod
    def _tipping(cl, x: list[float], off: int, ebar: float) -> tuple[bool, ...]:
        """A pressed tipping contact's flags: tipping, then coupling rows, near binding.

        ``|u_x|`` and ``|u_y|`` near their limits, then each coupling row within
        :data:`ACTIVE_GUESS` ``μ f`` of zero.
        """
        f = x[off + 2]
        c, g, b = cl.law.params
        lim_y = c * f**g * f / b
        w = (x[off], x[off + 1], f, b * x[off + 3], b * x[off + 4], ebar * x[off + 5])
        rows = cl.formulation.polish_coupling(cl.law.form, f, cl.law.params, cl.mu, w)
        coupled = [r >= -ACTIVE_GUESS * cl.mu * f for r in rows]
        # on a coupling row the start is the restriction's point, whose m_y limit is exact
        # at f: there it binds only within ACTIVE_GUESS
        y_guess = 1.0 - ACTIVE_GUESS if any(coupled) else TIPPING_Y_GUESS
        tip_x = abs(x[off + 3]) >= (1.0 - ACTIVE_GUESS) * f
        tip_y = abs(x[off + 4]) >= y_guess * lim_y
        if tip_x and tip_y and any(coupled[c] and coupled[7 - c] for c in range(4)):
            # at a corner the rows of signs (s1, s2, −1) and (−s1, −s2, +1) sum to the two
            # tipping limits: the four are dependent (a singular KKT system); the m_y limit
            # is implied by the other three and is left out
            tip_y = False
        return (tip_x, tip_y, *coupled)


def _utilisation(cl, x: list[float], off: int, ebar: float) -> float:
    """``‖(f_x, f_y, m_z/e(f))‖/(μ f)`` of a tipping contact at the unknowns ``x``."""
    f = x[off + 2]
    if not f > 0.0:
        return 0.0
    mz = ebar * x[off + 5]
    return math.sqrt(x[off] ** 2 + x[off + 1] ** 2 + (mz / cl.arm(f)) ** 2) / (cl.mu * f)


def _round_masks(blk: Block, state: list[int], x: list[float]) -> tuple[list, list]:
    """A round's masks ``R`` (held unknowns) and ``a`` (active friction limits).

    Held: the torsion unknown of a contact without torsion (the shape's
    :attr:`~grasp.solvers.polish.block.Shape.held`) and every unknown of a released contact;
    they are set to zero in ``x``.
    """
    lay = blk.layout
    R = list(lay.shape.held)
    for tc, torsion in zip(lay.tcols, lay.torsion, strict=True):
        if not torsion:
            x[tc] = 0.0
    if 0 in state:
        for j, s in enumerate(state):
            if s == 0:
                off, width = blk.offsets[j], lay.widths[j]
                R[off : off + width] = [1.0] * width
                x[off : off + width] = [0.0] * width
    return R, [1.0 if s == 1 else 0.0 for s in state]


def _masks(blk: Block, pat: _Pattern, x: list[float], ev: Evaluator) -> None:
    """Write the pattern's masks (:func:`_round_masks`) and flags into the input."""
    R, active = _round_masks(blk, pat.state, x)
    ev.set_pattern([*R, *active, *pat.tips, *pat.rows])


def _newton(blk: Block, pat: _Pattern, x: list[float], ev: Evaluator, calls: list[int]):
    """Up to MAX_CALLS calls; ``(out, head, x, err, low)`` or None (budget spent, not finite).

    ``head``: the packed output before the second-order test, as floats; ``x`` its unknowns.
    """
    err, low, out, head = math.inf, [], None, []
    scale = blk.check_scale
    N, fz_at, offsets = blk.N, blk.layout.fz_at, blk.offsets
    state = pat.state
    every = 0 not in state  # every contact presses
    errors = ev.errors_at
    for _ in range(MAX_CALLS):
        if calls[0] == MAX_TOTAL_CALLS:
            return None
        calls[0] += 1
        ev.x[:] = x
        out = ev.run()
        head = ev.head.tolist()
        if not math.isfinite(sum(head)) and not all(map(math.isfinite, head)):
            return None  # (a finite sum: every entry is finite)
        x = head[:N]
        fz = x[fz_at] if fz_at is not None else [x[off + 2] for off in offsets]
        if every:
            pressed = masked = fz
        else:  # the pressed contacts' forces; in ``masked`` a released one is inf
            pressed = [f for f, s in zip(fz, state, strict=True) if s]
            masked = [f if s else math.inf for f, s in zip(fz, state, strict=True)]
        fmax = max(pressed, default=0.0)
        if not fmax > 0.0:  # nothing presses: no grasp to certify
            return None
        f_low = min(masked)
        if f_low <= RELEASE_FRACTION * fmax:  # a force driven to zero: the first lowest
            low = [masked.index(f_low)]
            break
        e = head[errors : errors + 5]
        err = max(e[0], e[1] / scale, e[2] / scale, e[3] / scale, e[4] / scale)
        if err <= NEWTON_TOL or err > DIVERGED:
            break
    return out, head, x, err, low


def _correct(blk: Block, pat: _Pattern, head: list[float], ev: Evaluator, x: list[float]) -> bool:
    """Correct the pattern from the checks (True), or find nothing to correct (False).

    ``head``: the packed output (before the second-order test) as floats. The checks in
    order (:attr:`~grasp.solvers.polish.newton.Evaluator.checks`, empty ones left out): a
    negative multiplier frees its limit (friction, tipping, linear), then a violated limit
    binds (the same order), then a released contact whose reduced cost leaves the dual cone
    presses again.
    """
    for start, stop, attr, value, negative in ev.checks:
        vals = head[start:stop]
        if negative:  # a negative multiplier: that limit is not binding
            pick = min(vals)
            hit = pick < -MULTIPLIER_TOL
        else:  # a violated limit binds
            pick = max(vals)
            hit = pick > NEWTON_TOL * blk.check_scale
        if hit:
            getattr(pat, attr)[vals.index(pick)] = value
            return True
    start, stop = ev.gaps_at
    gaps = head[start:stop]
    if gaps and max(gaps) > MULTIPLIER_TOL:  # a released contact would rather press
        w = gaps.index(max(gaps))
        pat.state[w] = 1
        off = blk.offsets[w]
        x[off + 2] = 0.1 * max([x[o + 2] for o in blk.offsets])
        tip_index = [j for j, cl in enumerate(blk.laws) if cl.law.tipping]
        if w in tip_index:
            at = TIP_ROWS * tip_index.index(w)
            pat.tips[at : at + TIP_ROWS] = [False] * TIP_ROWS
        return True
    return False


def _second_order(blk: Block, out, ev: Evaluator) -> bool:
    """``H + ρ A_sᵀA_s`` positive definite on the free unknowns (Cholesky).

    ``A_s``: the equilibrium rows and the strongly active limits (the compiled function
    makes the matrix). LAPACK factors the lower triangle of ``ev.test`` (the matrix's
    transpose, Fortran order) in place: the factor overwrites it in the output.
    """
    _, info = lapack.dpotrf(ev.test, lower=1, overwrite_a=1)
    return info == 0


def polish_block(
    blk: Block,
) -> BlockResult | None:
    """One block: ``(x, Newton steps, rounds, residual, states, wrenches)`` or None.

    ``states``: per contact 0 released, 1 active, 2 inactive; ``wrenches``: (cases, k, 6)
    local wrenches of ``x`` [N, N·m] (entries below 1e-15 of the check scale zero).
    """
    if not blk.top > 0.0:
        return None
    ev = evaluator(blk.key)
    pat = _Pattern(blk)
    blk.write(ev, pat.values)  # the numbers and the first round's masks
    x = pat.x
    seen = {pat.key()}
    calls = [0]
    for round_ in range(1, MAX_ROUNDS + 1):
        if round_ > 1:
            key = pat.key()
            if key in seen:
                return None  # the corrections cycle
            seen.add(key)
            _masks(blk, pat, x, ev)
        res = _newton(blk, pat, x, ev, calls)
        if res is None:
            return None
        out, head, x, err, low = res
        if low:  # a force driven to zero: release the lowest, new round
            pat.state[low[0]] = 0
            continue
        if not err <= NEWTON_TOL:
            return None
        if _correct(blk, pat, head, ev, x):
            continue
        if not _second_order(blk, out, ev):
            return None
        W = ev.wrenches.reshape(blk.layout.wshape).copy()
        return BlockResult(
            x, calls[0] * STEPS_PER_CALL, round_, err * blk.check_scale, pat.state, W
        )
    return None
