"""``synthesize``: starts, search, verification, distinct grasps (docs/synthesis.md)."""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from grasp._parallel import one_blas_thread
from grasp._tomlfile import tomllib
from grasp.errors import PlausibilityWarning, ValidationError
from grasp.geometry import GraspObject
from grasp.grasping.build import build_problem, mounted_hand
from grasp.grasping.problem import GraspProblem
from grasp.grasping.problem_file import parse_problem
from grasp.hands.collision import link_clearances, self_clearances
from grasp.hands.edges import edge_distance
from grasp.hands.hand import Hand, as_pose
from grasp.hands.kinematics import contact_kinematics
from grasp.hands.placement import default_edge_clearance
from grasp.quality.closure import force_closure
from grasp.synthesis import inputs
from grasp.synthesis.kinematics import HandOnObject, StartEval
from grasp.synthesis.result import GraspSet, Optimality, SynthesizedGrasp
from grasp.synthesis.search import ALPHA_START, REASONS, Search, Track
from grasp.synthesis.starts import Start, make_starts, start_class

#: Two grasps are the same when their base positions are within DISTINCT_POSITION [m],
#: their base orientations within DISTINCT_ANGLE [rad] and every joint within
#: DISTINCT_JOINT [rad or m] of each other.
DISTINCT_POSITION, DISTINCT_ANGLE, DISTINCT_JOINT = 0.01, 0.2, 0.2
#: A verified grasp's gaps [m] and penetrations (links, tips, self) [m] may be this large.
VERIFY_TOL = 1e-6
#: A grasp is a local optimum when no perturbation lowered J by more than this (relative).
LOCAL_TOL = 1e-5
#: Iterations, then pattern-search rounds, of the polish of the grasps that fail the
#: local-optimality check (:func:`certify`).
POLISH_ITERS, POLISH_ROUNDS = 40, 8
#: The verification's Gauss-Newton on the gaps of hemicylinder tips (:func:`line_polish`):
#: most iterations and the gap tolerance [m].
LINE_POLISH_ITERS, LINE_POLISH_TOL = 30, 1e-13
#: Size of the optimality perturbations (scaled units: rad, or the object's bounding radius).
PERTURBATION_SIZE = 1e-3


def _distance(a: Track, b: Track) -> float:
    """Pose/joint distance of two tracks: < 1 means the same grasp (DISTINCT_* above)."""
    Ta, Tb = a.ev.base_pose, b.ev.base_pose
    dp = float(np.linalg.norm(Ta.translation - Tb.translation)) / DISTINCT_POSITION
    R = Ta.rotation.T @ Tb.rotation
    ang = float(np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0))) / DISTINCT_ANGLE
    dq = float(np.max(np.abs(a.ev.q - b.ev.q))) / DISTINCT_JOINT
    return max(dp, ang, dq)


def _starts_of(hand: Hand, obj: GraspObject, starts: Any, n: int, gravity, seed: int, fingers=None):
    if starts is None:
        return make_starts(hand, obj, max(2 * n, 8), gravity, seed, fingers)
    if isinstance(starts, bool) or not isinstance(starts, int | Sequence):
        raise ValidationError("starts", starts, "None, a number of starts or (base_pose, q0) pairs")
    if isinstance(starts, int):
        if starts < 1:
            raise ValidationError("starts", starts, "at least one start")
        return make_starts(hand, obj, starts, gravity, seed, fingers)
    if len(starts) == 0:
        raise ValidationError("starts", starts, "at least one start")
    if all(isinstance(s, Start) for s in starts):  # the CLI's chunks of one start list
        return list(starts)
    out = []
    for i, item in enumerate(starts):
        if not isinstance(item, Sequence) or len(item) != 2:
            raise ValidationError(f"starts[{i}]", item, "a (base_pose, q0) pair")
        T = as_pose(item[0])
        q0 = (
            hand.preshape
            if item[1] is None
            else np.clip(hand.check_q(item[1]), hand.lower, hand.upper)
        )
        rpy = np.asarray(pin.rpy.matrixToRpy(T.rotation), dtype=float)
        out.append(
            Start(i, np.array(T.translation), rpy, q0, start_class(hand, T.rotation, gravity))
        )
    return out


class _Verifier:
    """Builds each candidate's problem file, solves it with :func:`grasp.solve`, checks it."""

    def __init__(
        self,
        tables: Mapping[str, Any],
        hand: Hand,
        spec,
        search: Search,
        require_closure: bool = True,
        require_six_axis: bool = True,
    ) -> None:
        self.tables, self.hand, self.spec, self.search = tables, hand, spec, search
        self.require_closure = require_closure
        self.require_six_axis = require_six_axis
        self.edge_clearances = search.hob.edge_clearances

    def __call__(self, t: Track, rank: int) -> SynthesizedGrasp | str:
        from grasp.solvers import solve

        t.ev = line_polish(self.search, t.ev)
        ev, spec, hand = t.ev, self.spec, self.hand
        fingers = spec.hand.fingers
        name = f"{spec.name}-{rank}"
        tables = inputs.grasp_tables(self.tables, ev.q, ev.position, ev.rpy, name)
        problem = build_problem(parse_problem(tomllib.loads(inputs.dump_toml(tables))))
        sol = solve(problem)
        if sol.status != "optimal":
            return "torque limits" if sol.status == "infeasible" else "not verified"
        T = ev.base_pose
        kin = contact_kinematics(hand, ev.q, spec.object, fingers, base_pose=T)
        links = link_clearances(hand, ev.q, spec.object, T, fingers=fingers)
        own = self_clearances(hand, ev.q)
        link_min = min(links.values()) if links else np.inf
        self_min = min(own.values()) if own else np.inf
        ok = (
            np.max(np.abs(kin.gaps)) <= VERIFY_TOL
            and all(c.on_pad for c in kin.contacts)
            and hand.within_limits(ev.q)
            and link_min >= -VERIFY_TOL
            and self_min >= -VERIFY_TOL
        )
        if not ok:
            return "collisions"
        if self.edge_clearances is not None:  # the library's own distance, not the search's
            d = [edge_distance(spec.object, c.point_world) for c in kin.contacts]
            if any(di < ci - VERIFY_TOL for di, ci in zip(d, self.edge_clearances, strict=True)):
                return "too near an edge"
        if self.require_closure and not force_closure(problem).is_force_closure:
            return "not force closure"
        if self.require_six_axis and not resists_six_directions(problem):
            return "cannot resist the six directions"
        if t.check is None:
            certify(self.search, [t])
        pg, dec, m = t.check
        opt = Optimality(pg, dec, m, PERTURBATION_SIZE, dec <= LOCAL_TOL)
        return SynthesizedGrasp(
            rank=rank,
            fingers=tuple(fingers),
            base_position=ev.position.copy(),
            base_rpy=ev.rpy.copy(),
            q=ev.q.copy(),
            points=np.array([c.point_world for c in kin.contacts]),
            frames=np.array([c.frame_world for c in kin.contacts]),
            solution=sol,
            link_clearance=float(link_min),
            self_clearance=float(self_min),
            clearances=links,
            optimality=opt,
            start=t.start.index,
            start_class=t.start.klass,
            iterations=t.iterations,
            objective_search=float(t.J),
            tables=tables,
            object_transform=spec.object.transform,
        )


def line_polish(search: Search, ev: StartEval, iters: int = LINE_POLISH_ITERS) -> StartEval:
    """``ev`` with its gaps closed to ``LINE_POLISH_TOL`` [m] (hemicylinder tips only).

    Gauss-Newton on the gap rows alone (the tip gaps and the axis ends',
    :mod:`grasp.synthesis.kinematics`) from the search's end point, joints at a limit held:
    the search closes them to ``GAP_TOL`` (0.1 µm), but a hemicylinder whose axis ends
    stand off by more than the indentation of a contact at its least normal force
    touches at a point for :func:`grasp.solve` (its line-contact warning). The
    steps move the hand by about ``GAP_TOL``. A hemisphere's ``ev`` is returned as is.
    """
    hob = search.hob
    if not hob.cylinders.size:
        return ev
    for _ in range(iters):
        if float(np.max(np.abs(ev.gaps))) <= LINE_POLISH_TOL:
            break
        g, G = ev.gap_system()  # on a cylinder with the alignment rows (first order)
        A = G * search.D
        free = np.ones(A.shape[1], dtype=bool)
        free[6:] = (ev.q > search.lo + 1e-12) & (ev.q < search.hi - 1e-12)
        du = np.zeros(A.shape[1])
        du[free] = np.linalg.lstsq(A[:, free], -g, rcond=None)[0]
        ev = hob.evaluate(*search._move(ev, du))
    return ev


def resists_six_directions(problem: GraspProblem) -> bool:
    """The contacts hold each of the six protocol loads, and the protocol's grip is pressable.

    The problem with six load cases (``grasp.sim.protocol.six_axis_problem``: the
    problem's own extra wrench plus ``m · 10 m/s²`` [N] along ±x, ±y, ±z of the world,
    gravity off, as in the protocol's trials) must have an answer with every case within
    the contacts' normal-force bounds [N] and the joint torque limits [N·m]; then the
    single grip the protocol commands from that answer (``grasp.sim.protocol.one_grip``:
    the mean of the six contact wrenches, balanced and scaled so that every tip presses
    its hardest direction's normal force) must itself stay within the joint torque limits
    (``grasp.sim.protocol.within_torque_limits``): each direction solving alone does not
    make that grip pressable (a 4-finger ball grasp needed its mean scaled by 4.05).
    The extra wrench is the problem's own when it has one load case (as ``grasp simulate
    --protocol six-axis``), none when it has several (e.g. the six disturbances themselves
    as load cases). A massless object has no disturbance: True. Needs no MuJoCo (the
    protocol's load definition only).

    The six cases of a ``min_normal_force`` problem (without an uncertainty box) are first
    solved without the hand data by the compiled engine (:func:`_six_without_torques`);
    only when that answer breaks a torque limit (or for other problems) is the
    whole problem solved, by the sequential method without IPOPT's rescue (Clarabel for
    convex contact models, as ``method="auto"``): a six-load problem that method cannot
    solve is refused (on the Allegro benchmark cases the rescue cost 0.3–1.8 s per
    refused grasp and made none of them optimal).
    """
    from grasp.sim.protocol import one_grip, six_axis_problem, within_torque_limits
    from grasp.solvers import solve

    mass = float(problem.mass)
    if mass <= 0.0:
        return True
    if problem.n_cases > 1:
        problem = dataclasses.replace(problem, wrench=np.zeros(6))
    six = six_axis_problem(problem, mass)
    extra = np.asarray(problem.wrench, dtype=float)[0]
    with warnings.catch_warnings():  # the load check, not the answer
        warnings.simplefilter("ignore", PlausibilityWarning)
        # the compiled engine's least force (a min_normal_force problem without a (c, γ) box)
        plain = six.objective == "min_normal_force" and not six.uncertainty
        quick = _six_without_torques(six) if plain else None
        if quick is False:  # a case the contacts cannot resist even without torque limits
            return False
        if quick is not None and all(within_torque_limits(six, w) for w in quick):
            wrenches = quick  # the least force without the limits is within them: optimal
        else:
            sol = solve(six, method="clarabel" if six.convex else "sequential")
            if not sol.found:
                return False
            wrenches = sol.wrenches_local
    grip, _ = one_grip(six, wrenches, extra)
    return bool(within_torque_limits(six, grip))


def _six_without_torques(six: GraspProblem) -> np.ndarray | bool | None:
    """The six-case problem's least-force answer without its hand data (compiled engine).

    :func:`~grasp.solvers.batch.solve_contact_sets` on the contacts without Jacobians,
    torque limits or weight torques (one row, its six load cases; no IPOPT rescue): the
    local wrenches (6, k, 6) when optimal, False when infeasible (then the problem with
    the torque limits is infeasible too), None otherwise. An optimal answer whose joint
    torques are within the limits is an optimum of the problem with them (the limits only
    remove points); :func:`resists_six_directions` solves the whole problem otherwise.
    """
    from grasp.solvers.batch import solve_contact_sets

    contacts = [dataclasses.replace(c, jacobian=None) for c in six.contacts]
    tpl = dataclasses.replace(
        six, contacts=contacts, torque_limits=None, joint_torque_offset=None, hand=None
    )
    P = np.array([[c.point_world for c in six.contacts]])
    R = np.array([[c.frame_world for c in six.contacts]])
    res = solve_contact_sets(tpl, P, R, rescue=False)
    if res.status[0] == "optimal":
        return np.asarray(res.wrenches_local[0])
    if res.status[0] == "infeasible":
        return False
    return None


def _six_template(template: GraspProblem, mass: float) -> GraspProblem | None:
    """The batched template of the six protocol loads at the search's contacts, or None.

    As :func:`resists_six_directions` builds them from a grasp's problem: the problem's own
    extra wrench (its one load case's; none with several) plus ``m · 10 m/s²`` along ±x,
    ±y, ±z, gravity off; None for a massless object (no disturbance).
    """
    from grasp.sim.protocol import disturbances

    if mass <= 0.0:
        return None
    wrench = np.asarray(template.wrench, dtype=float).reshape(-1, 6)
    extra = wrench[0] if wrench.shape[0] == 1 else np.zeros(6)
    return dataclasses.replace(
        template, wrench=extra + disturbances(mass), mass=0.0, gravity=(0.0, 0.0, 0.0)
    )


def _six_direction_cases(spec) -> bool:
    """Whether the spec's load cases are the six protocol loads of its object, gravity off.

    Then the search holds the protocol's one grip within the torque limits too
    (:class:`~grasp.synthesis.search.Search`'s ``grip``), as :func:`resists_six_directions`
    checks it from the same six cases.
    """
    from grasp.sim.protocol import disturbances

    mass = float(spec.object.mass)
    if mass <= 0.0 or np.any(np.asarray(spec.gravity, dtype=float) != 0.0):
        return False
    W = np.asarray(spec.external_wrenches() if spec.has_load_set else spec.wrenches, dtype=float)
    six = np.asarray(disturbances(mass), dtype=float)
    if W.shape != six.shape:
        return False
    return bool(np.allclose(np.sort(W, axis=0), np.sort(six, axis=0), rtol=1e-9, atol=1e-12))


def certify(search: Search, tracks: list[Track]) -> None:
    """The local-optimality check of ``tracks``, and a batched polish of those it fails.

    Every track's perturbations (:meth:`Search.perturbations_many`) are solved in one batch.
    The tracks where a move lowered J by more than :data:`LOCAL_TOL` go on together: up to
    ``POLISH_ITERS`` more iterations of the search (one batched solve per iteration for
    all of them), then up to ``POLISH_ROUNDS`` rounds of a pattern search: each track
    still failing the check moves to its best perturbation and is checked again with new
    random directions (the projected-gradient steps can stall at the kinks these moves get
    across). Each track's ``check`` holds the answer at its final iterate.
    """
    live = [t for t in tracks if t.ev is not None and t.state != "failed"]
    for r in range(POLISH_ROUNDS + 1):
        if not live:
            break
        seeds = [t.start.index + 1000 * r for t in live]
        last = r == POLISH_ROUNDS
        checks = search.perturbations_many(
            live, size=PERTURBATION_SIZE, seeds=seeds, moves=r > 0 and not last
        )
        nxt = []
        for t, c in zip(live, checks, strict=True):
            t.check = c
            if c[1] > LOCAL_TOL and not last:  # a descent was found: go on from here
                nxt.append(t)
                if r > 0:  # moved: its check was of the point before
                    t.check = None
        if r == 0 and nxt:
            for t in nxt:
                t.state, t.alpha, t.bundle = "active", ALPHA_START, []
            for _ in range(POLISH_ITERS):
                if not any(t.state == "active" for t in nxt):
                    break
                search.step(nxt)
        live = nxt
    for t in tracks:
        if t.state == "active" and t.check is not None:
            t.state = "converged"


def _least_violated(search: Search, tracks: list[Track]) -> dict[str, int] | None:
    """The load case infeasible for the fewest starts that reached the object."""
    bad = [t for t in tracks if t.reason == "infeasible under the loads" and t.ev is not None]
    tpl = search.template
    if not bad or tpl.n_cases < 2:
        return {"case": 0, "starts": len(bad)} if bad else None
    counts = []
    for c in range(tpl.n_cases):
        one = dataclasses.replace(tpl, wrench=tpl.external_wrenches[c], mass=0.0)
        P = np.array([t.ev.points for t in bad])
        R = np.array([t.ev.frames for t in bad])
        from grasp.solvers.batch import solve_contact_sets

        with warnings.catch_warnings():  # the starts' contact sets, not answers
            warnings.simplefilter("ignore", PlausibilityWarning)
            res = solve_contact_sets(one, P, R, engine=search.engine)
        counts.append(int(np.sum(res.status != "optimal")))
    c = int(np.argmin(counts))
    return {"case": c, "starts": counts[c]}


@one_blas_thread()
def synthesize_tables(
    tables: Mapping[str, Any],
    *,
    n_grasps: int = 16,
    starts: Any = None,
    seed: int = 0,
    max_iter: int = 60,
    engine: str = "auto",
    progress: Callable[[str, int, int], None] | None = None,
    require_closure: bool = True,
    require_six_axis: bool = True,
    edge_clearance: float | None = None,
) -> GraspSet:
    """:func:`synthesize` on the tables of a problem file without contacts (``grasp synthesize``).

    ``progress(stage, done, total)`` is called as starts are placed, iterations run and
    grasps verified. ``require_closure``, ``require_six_axis``, ``edge_clearance``: as in
    :func:`synthesize`.
    """
    t0 = time.perf_counter()
    if isinstance(n_grasps, bool) or not isinstance(n_grasps, int) or n_grasps < 1:
        raise ValidationError("n_grasps", n_grasps, "an integer >= 1")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 0:
        raise ValidationError("max_iter", max_iter, "an integer >= 0")
    if not isinstance(require_closure, bool):
        raise ValidationError("require_closure", require_closure, "True or False")
    if not isinstance(require_six_axis, bool):
        raise ValidationError("require_six_axis", require_six_axis, "True or False")
    check_edge_clearance(edge_clearance)
    spec = inputs.check_tables(tables)
    hand = mounted_hand(spec)
    fingers = spec.hand.fingers
    gravity = spec.gravity
    start_list = _starts_of(hand, spec.object, starts, n_grasps, gravity, seed, fingers)
    hob = HandOnObject(hand, spec.object, fingers, edge_clearances(hand, fingers, edge_clearance))
    search = Search(
        hand,
        hob,
        inputs.template(spec),
        hand.description.torque_limits(spec.hand.torque_limit),
        gravity if spec.hand.gravity_torques else None,
        engine,
        grip=require_six_axis and _six_direction_cases(spec),
    )
    if require_six_axis and not search.grip:
        search.six = _six_template(search.template, float(spec.object.mass))
    report = progress or (lambda *a: None)
    tracks = search.place_many(start_list, fingers)
    report("place", len(start_list), len(start_list))
    placed = [t for t in tracks if t.state == "active"]
    search.take(placed, [t.ev for t in placed], first=True)
    for it in range(max_iter):
        if not any(t.state == "active" for t in tracks):
            break
        search.step(tracks)
        report("search", it + 1, max_iter)
    certify(search, _candidates(tracks, n_grasps))
    grasps, kept = _choose(
        tracks,
        n_grasps,
        _Verifier(tables, hand, spec, search, require_closure, require_six_axis),
        report,
        max_iter,
    )
    outcomes: dict[str, dict[str, int]] = {}
    for t in tracks:
        counts = outcomes.setdefault(
            t.start.klass, {"grasp": 0, "duplicate": 0, **dict.fromkeys(REASONS, 0)}
        )
        counts[t.reason or "unused"] = counts.get(t.reason or "unused", 0) + 1
    return GraspSet(
        grasps=tuple(grasps),
        outcomes=outcomes,
        starts=len(start_list),
        seconds=time.perf_counter() - t0,
        evaluations=search.evaluations,
        batch_calls=search.batch_calls,
        least_violated=None if grasps else _least_violated(search, tracks),
    )


def check_edge_clearance(edge_clearance: Any, name: str = "edge_clearance") -> float | None:
    """``edge_clearance`` checked: None, or a finite number >= 0 [m] (a ValidationError)."""
    if edge_clearance is None:
        return None
    ok = isinstance(edge_clearance, int | float | np.floating | np.integer) and not isinstance(
        edge_clearance, bool
    )
    if not ok or not (np.isfinite(edge_clearance) and edge_clearance >= 0):
        raise ValidationError(
            name, edge_clearance, "a number >= 0 m (0: off), or None (R/2 per tip)"
        )
    return float(edge_clearance)


def edge_clearances(
    hand: Hand, fingers: Sequence[str], edge_clearance: float | None
) -> np.ndarray | None:
    """Per contact, its least distance [m] to an edge of its face; None when off (0).

    None: :func:`~grasp.hands.placement.default_edge_clearance` of each tip (``R/2``), as
    :func:`~grasp.hands.placement.place_fingertips` keeps them.
    """
    if edge_clearance is None:
        return np.array([default_edge_clearance(hand.tip(f)) for f in fingers])
    if edge_clearance == 0:
        return None
    return np.full(len(fingers), float(edge_clearance))


def _rank_key(t: Track) -> tuple[bool, float]:
    """Tracks within the torque limits first (a phase-1 track rarely verifies), then by J."""
    return (t.violation > 0.0, t.J)


def _candidates(tracks: list[Track], n_grasps: int) -> list[Track]:
    """The first ``n_grasps`` distinct tracks by search objective.

    Those :func:`_choose` verifies first, unless the polish or the verification changes them.
    """
    ordered = sorted((t for t in tracks if t.ev is not None and t.state != "failed"), key=_rank_key)
    out: list[Track] = []
    for t in ordered:
        if len(out) >= n_grasps:
            break
        if not any(_distance(t, k) < 1.0 for k in out):
            out.append(t)
    return out


def _choose(tracks: list[Track], n_grasps: int, verify: _Verifier, report, max_iter: int = 0):
    """Distinct verified grasps, best (search objective) first; each track gets its outcome.

    The end points refused as ``cannot resist the six directions`` are then searched
    again with the six protocol loads' torques as a constraint
    (:meth:`~grasp.synthesis.search.Search.repair`, up to ``max_iter`` iterations, all
    together) and verified again while there is room.
    """
    ordered = sorted((t for t in tracks if t.ev is not None and t.state != "failed"), key=_rank_key)
    kept: list[Track] = []
    grasps: list[SynthesizedGrasp] = []
    six: list[Track] = []

    def consider(t: Track) -> None:
        if len(grasps) >= n_grasps:
            t.reason = "unused"
            return
        if any(_distance(t, k) < 1.0 for k in kept):
            t.reason = "duplicate"
            return
        out = verify(t, len(grasps))
        if isinstance(out, str):
            t.reason = out
            if out == "cannot resist the six directions":
                six.append(t)
            return
        t.reason = "grasp"
        kept.append(t)
        grasps.append(out)
        report("verify", len(grasps), n_grasps)

    for t in ordered:
        consider(t)
    if six and len(grasps) < n_grasps and max_iter > 0 and verify.search.six is not None:
        again = verify.search.repair(list(six), max_iter)
        for t in sorted(again, key=_rank_key):
            consider(t)
    # rank by the verified objective (torque limits can reorder)
    grasps.sort(key=lambda g: g.objective)
    grasps = [dataclasses.replace(g, rank=i) for i, g in enumerate(grasps)]
    return grasps, kept


def synthesize(
    hand: Hand | str,
    obj: GraspObject,
    fingers: Sequence[str],
    loads: Mapping[str, Any] | None = None,
    *,
    fingertip: Mapping[str, Any] | None = None,
    objective: str = "min_normal_force",
    n_grasps: int = 16,
    starts: Any = None,
    seed: int = 0,
    max_iter: int = 60,
    torque_limit: Any = None,
    engine: str = "auto",
    progress: Callable[[str, int, int], None] | None = None,
    require_closure: bool = True,
    require_six_axis: bool = True,
    edge_clearance: float | None = None,
) -> GraspSet:
    """Grasps of ``obj`` by ``fingers`` that need the least grip force (docs/synthesis.md).

    Args:
        hand: A registry hand name (or a :class:`~grasp.hands.hand.Hand`: its name is used;
            the fingertip mounted is ``fingertip``).
        obj: A :class:`~grasp.geometry.Sphere`, :class:`~grasp.geometry.Cylinder`,
            :class:`~grasp.geometry.Box` or :class:`~grasp.geometry.mesh.MeshObject` (read
            with ``from_file``: its problem file names the file), posed in the world, with
            its mass [kg].
        fingers: Contacting fingers (e.g. ``("thumb", "index", "middle")``).
        loads: A problem file's ``[load]`` table: ``gravity`` [m/s²] (default
            ``(0, 0, -9.81)``), ``wrench`` or ``wrenches`` (extra load cases [N, N·m],
            world, about the object's origin); ``mass = {min, max}`` [kg] and
            ``center_of_mass`` (as in ``[object]``) make a load set.
        fingertip: A ``[fingertip]`` table (hemisphere; default: the hand's tip radius,
            RTV 1701, μ = 1, ``power_law``).
        objective: ``"min_normal_force"`` (Σ f_z over the load cases), the only one.
        n_grasps: Most grasps returned.
        starts: None (``max(2 n_grasps, 8)`` starts), a number of starts, or a list of
            ``(base_pose, q0)`` pairs (``q0`` None: the pre-shape).
        seed: Seed of the starts' spread.
        max_iter: Most search iterations.
        torque_limit: ``[hand] torque_limit`` (None: the hand's own limits).
        engine: ``solve_contact_sets``'s engine (``"auto"``: batched where numba is).
        progress: ``progress(stage, done, total)`` callback.
        require_closure: Keep only grasps in force closure
            (:func:`grasp.quality.closure.force_closure`: the contacts can resist every
            wrench given enough squeeze); the others end as ``"not force closure"``.
            False keeps the least-force grasp for the given loads alone, which under
            the weight alone can be a cradle (the fingers under the object).
        require_six_axis: Keep only grasps whose contacts hold each of the six protocol
            loads (:func:`resists_six_directions`); the others end as ``"cannot resist
            the six directions"``.
        edge_clearance: On a box, a cylinder or a mesh, the least distance [m] from each
            contact to an edge of its face (a cap rim, a mesh's crease;
            :func:`grasp.hands.edges.edge_distance`),
            a constraint of the search and of the verification (a grasp that cannot keep
            it ends as ``"too near an edge"``). None: each tip's
            :func:`~grasp.hands.placement.default_edge_clearance` (``R/2``, as
            :func:`~grasp.hands.placement.place_fingertips`); 0: off (contacts may sit
            on an edge, where the patch model does not hold: the solution warns).

    Returns:
        A :class:`~grasp.synthesis.result.GraspSet`, best first; empty with
        :attr:`~grasp.synthesis.result.GraspSet.reasons` when no start gives a grasp.

    Raises:
        ValidationError: a bad argument (named), e.g. zero starts or a NaN load.
        UnknownNameError: an unknown hand or finger (the known ones listed).
    """
    if objective != "min_normal_force":
        raise ValidationError("objective", objective, "min_normal_force")
    name = hand.name if isinstance(hand, Hand) else hand
    if not isinstance(name, str):
        raise ValidationError("hand", hand, "a hand name or a Hand")
    if isinstance(fingers, str):
        fingers = (fingers,)
    from grasp.hands.hand import load_hand

    h = hand if isinstance(hand, Hand) else load_hand(name)
    for f in fingers:
        h.tip(f)  # an unknown finger raises, listing the known
    radius = h.tip(fingers[0]).radius if fingers else 0.012
    tables = inputs.tables_from_arguments(
        name, obj, fingers, loads, fingertip, radius, torque_limit=torque_limit
    )
    return synthesize_tables(
        tables,
        n_grasps=n_grasps,
        starts=starts,
        seed=seed,
        max_iter=max_iter,
        engine=engine,
        progress=progress,
        require_closure=require_closure,
        require_six_axis=require_six_axis,
        edge_clearance=edge_clearance,
    )
