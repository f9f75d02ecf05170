"""Conic programs kept between sequential solves (:class:`ProgramCache`)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any

from grasp.grasping.problem import GraspProblem
from grasp.solvers import conic
from grasp.solvers.clarabel import ClarabelProgram
from grasp.solvers.conic import Geometry


class ProgramCache:
    """Conic programs kept between sequential solves, one per structure (LRU).

    A solve checks a program out (no other solve can use it meanwhile) and puts it back
    when done, so one cache can serve several threads; the lock guards only the table.
    A reused solver keeps Clarabel's equilibration of the first problem it was built
    for, so where an optimum is not unique the wrenches may differ (on the optimal face)
    from those of a fresh program; every result is checked against the exact models.

    Args:
        maxsize: Largest number of programs kept.
    """

    def __init__(self, maxsize: int = 8) -> None:
        self.maxsize = int(maxsize)
        self._programs: OrderedDict[tuple, list[ClarabelProgram]] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def take(
        self,
        problem: GraspProblem,
        specs: list,
        settings: dict[str, Any] | None,
        geometry: Geometry | None = None,
    ) -> ClarabelProgram:
        """A program loaded with ``problem`` and ``specs`` (reused if one is free).

        ``geometry`` (the problem's, if already computed) only saves time.
        """
        key = (conic.structure_key(problem, specs), _settings_key(settings))
        with self._lock:
            free = self._programs.get(key)
            prog = free.pop() if free else None
            if prog is not None:
                self.hits += 1
            else:
                self.misses += 1
        if prog is None:
            return ClarabelProgram(problem, specs, settings=settings, geometry=geometry)
        prog.update(problem, specs, geometry=geometry)
        return prog

    def give(self, prog: ClarabelProgram, settings: dict[str, Any] | None) -> None:
        """Put ``prog`` back for later solves."""
        key = (prog.structure.key, _settings_key(settings))
        with self._lock:
            self._programs.setdefault(key, []).append(prog)
            self._programs.move_to_end(key)
            while sum(len(v) for v in self._programs.values()) > self.maxsize:
                oldest = next(iter(self._programs))
                self._programs[oldest].pop(0)
                if not self._programs[oldest]:
                    del self._programs[oldest]


def _settings_key(settings: dict[str, Any] | None) -> tuple:
    return tuple(sorted((settings or {}).items()))
