"""The solvers' numerical tolerances and limits, each defined once with its reason.

Every module of the batched engine (:mod:`grasp.solvers.engine`) and of the CasADi polish
(:mod:`grasp.solvers.polish`) imports its tolerances, iteration limits and guesses from
here (the compiled kernels get them as arguments: numba's disk cache would keep a global's
old value; only the interior-point kernel's own step rules, ``_ipm.STEP_FRACTION`` and
``DIVERGENCE``, stay in that file); this module imports only from the contact layer, so any
solver module may use it.

**Two Newton polishes, one set of rules.** The engine's batched KKT polish
(:mod:`grasp.solvers.engine.kkt`) and the sequential method's CasADi polish certify a point
by the same tests, and where a test is the same its number is one name here:

- second-order sufficiency: ``H/max|H| + ρ AᵀA`` positive definite, rows of ``A`` of unit
  size, ρ = :data:`SECOND_ORDER_PENALTY` in both (the CasADi polish used 1e4 until issue
  24; with 1e6 its 862 recorded answers agree to 1e-15 and the same solves are certified);
- a released contact at a minimum of its own: its reduced cost in the dual cone of its
  feasible directions at zero force to within :data:`MULTIPLIER_TOL` (dimensionless: the
  objective's gradient has unit size in both);
- the smallest normal force at which an arm ``c f^γ`` is evaluated: :data:`MIN_PATCH_FORCE`
  (the contact models').

Where two constants have the same job but different values, they are two names, because
they are applied to different points or in different units:

- **Which limits are active.** The batched KKT polish guesses its active set from a point
  it did not compute itself. :data:`SWEEP_ACTIVE_TOLERANCE` (3e-3) is used at a
  frozen-patch sweep's point, which is not yet the exact optimum: a contact the exact
  optimum presses onto its limit can be just inside it there.
  :data:`KKT_ACTIVE_TOLERANCE` (1e-4) is the polish's own default, for a caller whose
  start is already near the exact optimum. :data:`GRADIENT_ACTIVE_TOLERANCE` (1e-5) is
  used at a *certified* solution (the KKT residual is below :data:`KKT_TOLERANCE` there),
  where a limit is either used to rounding or inactive, and a wrongly active limit would
  change the gradient, not only cost a rejected row. The CasADi polish starts every
  pressed contact active and a tipping limit active within :data:`ACTIVE_GUESS` (1e-3),
  at a frozen patch's point too.
- **Small forces.** :data:`MIN_PATCH_FORCE` (1e-12 N) keeps the exact torsion arm
  ``c_k c f^γ`` finite in the exact check and the KKT kernel; :data:`MIN_ARM_FORCE`
  (1e-6 N) is where the engine's sweeps evaluate a frozen arm and its tangent, whose
  slope ``γ e/f`` must stay bounded for the tilted cone.
- **Residuals.** :data:`KKT_TOLERANCE` (1e-9) accepts the batched polish's point;
  :data:`NEWTON_TOL` (1e-10) accepts the CasADi polish's, whose residual is relative to
  the block's force scale (the batched polish's is in newtons and dimensionless rows).
- **Small multipliers.** :data:`SMALL_MULTIPLIER` (1e-7) flags a batched row as degenerate
  (its gradient one-sided); :data:`STRONG_TOL` (1e-8) leaves a weakly active limit out of
  the CasADi polish's second-order test.
- **Rounds.** The batched polish changes its active set at most :data:`KKT_ROUNDS` times
  in one call (the caller then sweeps again); the CasADi polish at most
  :data:`MAX_ROUNDS` (the caller then takes a conic step).

Changing any value here changes answers: ``benchmarks/answers.py`` records and compares
them.
"""

from __future__ import annotations

from grasp.contact.models import MIN_PATCH_FORCE

__all__ = [
    "ACTIVE_GUESS",
    "BOUNDARY_FRACTION",
    "COMPLEMENTARITY_MARGIN",
    "COUPLING_ACTIVE_TOLERANCE",
    "DIVERGED",
    "FIRST_SWEEP_TOLERANCE",
    "GRADIENT_ACTIVE_TOLERANCE",
    "IPM_MAX_ITER",
    "IPM_TOLERANCE",
    "KKT_ACTIVE_TOLERANCE",
    "KKT_PENALTY",
    "KKT_ROUNDING",
    "KKT_ROUNDS",
    "KKT_STEPS",
    "KKT_TOLERANCE",
    "LIMIT_SLACK_ABS",
    "LIMIT_SLACK_REL",
    "MAX_CALLS",
    "MAX_ROUNDS",
    "MAX_SWEEPS",
    "MAX_TOTAL_CALLS",
    "MIN_ARM_FORCE",
    "MIN_PATCH_FORCE",
    "MULTIPLIER_TOL",
    "NEWTON_TOL",
    "PENALTY",
    "RANK_TOLERANCE",
    "REDUNDANT_COLUMN_TOLERANCE",
    "REDUNDANT_TOLERANCE",
    "RELEASED_FRACTION",
    "RELEASE_FRACTION",
    "RELEASE_TRY_FRACTION",
    "SECOND_ORDER_PENALTY",
    "SECOND_START",
    "SECOND_START_GAIN",
    "SMALL_MULTIPLIER",
    "STATIONARITY_TOLERANCE",
    "STEPS_PER_CALL",
    "STRONG_TOL",
    "SWEEPS",
    "SWEEP_ACTIVE_TOLERANCE",
    "TILT_FRACTION",
    "TIPPING_PROX",
    "TIPPING_Y_GUESS",
]

# --- the batched interior-point core (grasp.solvers.engine.convex, _ipm) ---------------

#: Relative tolerance of the kernel's residuals and duality gap (dimensionless; Clarabel's
#: default is 1e-8; the polish's active set needs the sweeps' points this close).
IPM_TOLERANCE = 1e-9

#: Iteration limit of the kernel (the benchmark's grasps need 7-18).
IPM_MAX_ITER = 60

# --- frozen-patch sweeps of the exact paths (engine.exact, engine.tipping) ---------------

#: Frozen-patch solves before the first polish; rows the polish does not accept get
#: another sweep and polish, up to :data:`MAX_SWEEPS` solves in all.
SWEEPS = 2

#: Largest number of frozen-patch solves per row (then the row goes to the reference path).
MAX_SWEEPS = 8

#: Relative tolerance of the first sweep's interior-point solves: they only start the
#: second, tilted, sweep (measured on the benchmark's 4000 rows: 19.2 instead of 23.6
#: interior-point iterations per row, the same certified optima to 1e-13; the rest of
#: the sweeps keep :data:`IPM_TOLERANCE`, which the polish's active set needs).
FIRST_SWEEP_TOLERANCE = 1e-4

#: A contact (or tipping limit) using at least 1 − this of its tilted frozen cone at a
#: sweep's point is active in the polish (dimensionless). A sweep's point is not yet the
#: exact one, so a contact the exact optimum presses onto its limit can be just inside it
#: there; with the polish's default :data:`KKT_ACTIVE_TOLERANCE`, 21 % of the benchmark's
#: power-law rows needed a third sweep, with 3e-3 2 % (a contact wrongly taken as active
#: gets κ < 0 and its row is rejected, as before).
SWEEP_ACTIVE_TOLERANCE = 3e-3

#: A hemicylinder's coupling row whose sweep slack is under this fraction of ``μ f_z`` is
#: first active in the polish (dimensionless). The rows are linear, so the sweep's slack
#: of a binding row is the interior-point tolerance's; with
#: :data:`SWEEP_ACTIVE_TOLERANCE` rows just inside a limit (1e-3 of it) were taken as
#: active and their Newton systems failed (measured on 120 benchmark grasps: 102 certified
#: with 3e-3, 108 with 1e-4, 109 with 1e-5 and 1e-6).
COUPLING_ACTIVE_TOLERANCE = 1e-5

#: Smallest force [N] at which a sweep evaluates a frozen arm ``c_k c f̄^γ`` and its slope.
MIN_ARM_FORCE = 1e-6

#: Contacts below this fraction of their case's largest normal force are frozen untilted
#: (secant limits), so that they can let go (dimensionless).
TILT_FRACTION = 0.1

# --- the batched KKT polish (engine.kkt, engine._kkt_nb) ------------------------------

#: Accepted KKT residual (N for the equilibrium rows, dimensionless for the others);
#: Newton stops at a hundredth of it.
KKT_TOLERANCE = 1e-9

#: Newton steps (rows stop earlier once converged; with 4, a few rows of the benchmark's
#: power-law grasps needed more frozen-patch sweeps or the reference path).
KKT_STEPS = 8

#: Default of :func:`grasp.solvers.engine.kkt.polish`: a contact using at least 1 − this
#: of its limit surface is active (dimensionless; for a start near the exact optimum).
KKT_ACTIVE_TOLERANCE = 1e-4

#: Penalty ρ of both polishes' second-order test ``H/max|H| + ρ AᵀA ≻ 0`` (constraint rows
#: of unit size): large enough that the test holds exactly when ``H`` is positive definite
#: on the constraints' null space, small enough to leave ``H`` above rounding.
SECOND_ORDER_PENALTY = 1e6

#: The batched polish's name of :data:`SECOND_ORDER_PENALTY`.
KKT_PENALTY = SECOND_ORDER_PENALTY

#: Active-set changes per batched polish (a limit added where violated, dropped where
#: κ < 0); a row still not certified gets another sweep.
KKT_ROUNDS = 3

#: Relative diagonal shift of the batched second-order test's Cholesky factorisation: on
#: a flat face of the optimum (an inactive contact whose moves equilibrium balances) the
#: test matrix has eigenvalues ~1e-16 of its size, positive or negative by rounding alone;
#: both count as definite.
KKT_ROUNDING = 1e-13

#: An inactive limit is violated when it is exceeded by more than this fraction of its
#: size plus :data:`LIMIT_SLACK_ABS` (batched polish; the limits' rounding level).
LIMIT_SLACK_REL = 1e-12

#: See :data:`LIMIT_SLACK_REL` [N].
LIMIT_SLACK_ABS = 1e-13

#: A contact whose normal force is below this fraction of the largest one of its case is
#: released, in the engine's answers and gradients (dimensionless).
RELEASED_FRACTION = 1e-6

#: A polish's free column whose part outside the span of the earlier free columns is
#: below this (unit columns) is redundant (held at its start).
REDUNDANT_COLUMN_TOLERANCE = 1e-9

#: Largest reduced cost of a redundant free component that the polish accepts
#: (dimensionless: moments times their arm).
REDUNDANT_TOLERANCE = 1e-8

#: The hemicylinder path's second start: its first frozen forces, as a multiple of the
#: first start's (the load shared equally); None: one start only. Measured on the
#: benchmark's 4000 grasps (the performance notes): 3 reaches every lower minimum
#: one-by-one ``solve`` finds there.
SECOND_START: float | None = 3.0

#: The second start's point is kept only if its objective is lower by more than this
#: (relative), so that rows both starts solve alike keep the first start's answer.
SECOND_START_GAIN = 1e-9

#: A cone of the convex core whose primal and dual parts are both within this of the
#: boundary (relative to their size) is not strictly complementary: the optimum is
#: degenerate there (the gradients' flag).
COMPLEMENTARITY_MARGIN = 1e-4

#: An active limit whose multiplier, at the size of the objective's gradient (``κ ∂φ/∂f_z``
#: for the limit surface), is below this is taken as a zero multiplier: the optimum is
#: degenerate (its active set is not unique) and the gradients one-sided.
SMALL_MULTIPLIER = 1e-7

# --- gradients at a certified solution (engine.gradients) ---------------------------

#: A limit is active when the certified wrench uses at least 1 − this of it.
GRADIENT_ACTIVE_TOLERANCE = 1e-5

#: Smallest singular value ratio of the stationarity system for a unique multiplier.
RANK_TOLERANCE = 1e-9

#: Largest stationarity residual (relative to the objective's unit gradient) of the
#: recovered multipliers; above it the row is flagged degenerate.
STATIONARITY_TOLERANCE = 1e-6

# --- the CasADi polish of the reference path (grasp.solvers.polish) ---------------------

#: The KKT residual (stationarity dimensionless, equilibrium and limit rows in N over the
#: force scale) at which a point is accepted.
NEWTON_TOL = 1e-10

#: Multipliers more negative than this (scaled to a dimensionless size) reject the CasADi
#: polish's point; a released contact whose reduced cost leaves the dual cone of its
#: feasible directions by more than this rejects either polish's (the objective's gradient
#: has unit size).
MULTIPLIER_TOL = 1e-9

#: A contact whose normal force is at most this fraction of the largest one of its block
#: is taken as released in the first guess (and when Newton drives it there): a guess,
#: which the active-set loop corrects, unlike the engine's :data:`RELEASED_FRACTION`.
RELEASE_FRACTION = 1e-4

#: Weight of the constraint rows in the second-order test ``H + ρ A_sᵀA_s ≻ 0``, relative
#: to the largest Hessian entry (rows of A scaled to unit size).
PENALTY = 1e6

#: A binding limit whose scaled multiplier is below this is *weakly* active: the
#: second-order test leaves it out (the tangent space it checks is then larger).
STRONG_TOL = 1e-8

#: Calls of the compiled function per round, rounds, and calls in all per block (a guess
#: that needs more is left to the sequential steps).
MAX_CALLS = 3
MAX_ROUNDS = 6
MAX_TOTAL_CALLS = 6

#: Newton steps per call of the compiled function.
STEPS_PER_CALL = 4

#: A KKT residual above this after a call means Newton is diverging from this guess.
DIVERGED = 100.0

#: Fraction of the distance to ``f_z = 0`` a damped Newton step may cover.
BOUNDARY_FRACTION = 0.9

#: A tipping limit starts binding when the start is within this fraction of it.
ACTIVE_GUESS = 1e-3

#: A hemicylinder's ``m_y`` tipping limit ``|m_y| ≤ a(f) f`` starts binding when the guess
#: uses this fraction of it or more. The frozen-patch start bounds ``m_y`` with the
#: half-width at its linearisation force ``f̄``, ``a(f̄) = a(f) (f̄/f)^γ``: a limit that
#: binds there uses only ``(f̄/f)^γ`` of the exact one (0.79 for ``f = 2 f̄``, Hertz
#: ``γ = 1/3``). With ``1 − ACTIVE_GUESS`` instead, 9 of 40 benchmark hemicylinder grasps
#: were certified from the start and 25 only after a conic step; with 0.7, 38 from the
#: start. A limit guessed binding that is not is freed by its negative multiplier.
TIPPING_Y_GUESS = 0.7

#: The proximal weight on a hemicylinder's tipping unknowns ``u = m/b``: the objective gets
#: ``½ (TIPPING_PROX/F) ‖u‖²``, ``F`` the larger of the force scale and the guess's largest
#: normal force. Internal tipping moments (pairs that cancel on the object) are free within
#: their limits, so without it the optimum is not unique and Newton's KKT matrix singular;
#: with it the polish certifies the optimum with the smallest tipping moments, a local
#: minimum of the true objective to within ``½ (TIPPING_PROX/F) Σ lim²`` (``lim ≤ f_z``:
#: about 1e-8 of the objective per tipping limit).
TIPPING_PROX = 1e-8

# --- the global check of the sequential method (grasp.solvers.global_check) -------------

#: A releasable variable patch (lower bound 0) whose normal force is at most this fraction
#: of the largest normal force of its load case, in every load case, is tried released
#: (dimensionless; as :data:`RELEASE_FRACTION`, a trial that the check then confirms).
RELEASE_TRY_FRACTION = 1e-4
