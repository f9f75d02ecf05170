"""The results database of a design study: one SQLite row per design × task.

Rows are written as they are computed and committed in small batches (default: every
row), so an interrupted sweep loses at most the batch in flight, and a rerun skips every
key already stored. The file is plain SQLite; the schema (:data:`SCHEMA`) is documented in
``docs/design.md``. Units: N, m, N·m, s.

Primary key: ``(design_key, task_key)``. ``design_key`` is the JSON list
``[shape, radius, length, material, friction, pressure]``; ``task_key`` is
``task name#hash of its geometry and load@hash of the study settings``, so a changed task
or changed settings never reuse stale rows.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from grasp.design.evaluate import DesignResult
from grasp.design.space import Design
from grasp.errors import OutputError, ProblemFileError

SCHEMA_VERSION = "3"

#: Columns added since schema version 1 (nullable: an older file gets them by ALTER TABLE).
ADDED_COLUMNS: tuple[str, ...] = (
    "peak_joint_torque",
    "joint_torque_ratio",
    "robust_grip_force",
    "robust_status",
)

#: Columns of ``results`` in order, with their SQL types.
COLUMNS: tuple[tuple[str, str], ...] = (
    ("design_key", "TEXT NOT NULL"),
    ("task_key", "TEXT NOT NULL"),
    ("shape", "TEXT NOT NULL"),
    ("radius", "REAL NOT NULL"),
    ("length", "REAL"),
    ("material", "TEXT NOT NULL"),
    ("friction", "REAL NOT NULL"),
    ("pressure", "TEXT NOT NULL"),
    ("task", "TEXT NOT NULL"),
    ("status", "TEXT NOT NULL"),
    ("reason", "TEXT NOT NULL"),
    ("grip_force", "REAL"),
    ("peak_force", "REAL"),
    ("half_width", "REAL"),
    ("half_length", "REAL"),
    ("reference_force", "REAL NOT NULL"),
    ("torsion_capacity", "REAL"),
    ("equivalent_radius", "REAL"),
    ("force_budget", "REAL NOT NULL"),
    ("disturbance_scale", "REAL"),
    ("disturbance_status", "TEXT NOT NULL"),
    ("extrapolated", "INTEGER NOT NULL"),
    ("warning", "TEXT NOT NULL"),
    ("solver", "TEXT NOT NULL"),
    ("seconds", "REAL NOT NULL"),
    ("wrenches", "TEXT"),
    ("created_at", "TEXT NOT NULL"),
    ("peak_joint_torque", "REAL"),
    ("joint_torque_ratio", "REAL"),
    ("robust_grip_force", "REAL"),
    ("robust_status", "TEXT"),
)

SCHEMA = (
    "CREATE TABLE IF NOT EXISTS results (\n  "
    + ",\n  ".join(f"{name} {kind}" for name, kind in COLUMNS)
    + ",\n  PRIMARY KEY (design_key, task_key)\n);\n"
    "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);"
)

_NAMES = [name for name, _ in COLUMNS]


def _row(result: DesignResult) -> tuple[Any, ...]:
    d = result.to_dict()
    d["extrapolated"] = int(result.extrapolated)
    d["wrenches"] = None if result.wrenches is None else json.dumps(result.wrenches)
    d["created_at"] = time.strftime("%Y-%m-%dT%H:%M:%S")
    return tuple(d[name] for name in _NAMES)


def _result(row: sqlite3.Row) -> DesignResult:
    r = dict(row)
    design = Design(
        r["shape"], r["radius"], r["length"], r["material"], r["friction"], r["pressure"]
    )
    return DesignResult(
        design=design,
        task=r["task"],
        design_key=r["design_key"],
        task_key=r["task_key"],
        status=r["status"],
        reason=r["reason"],
        grip_force=r["grip_force"],
        peak_force=r["peak_force"],
        half_width=r["half_width"],
        half_length=r["half_length"],
        reference_force=r["reference_force"],
        torsion_capacity=r["torsion_capacity"],
        equivalent_radius=r["equivalent_radius"],
        force_budget=r["force_budget"],
        disturbance_scale=r["disturbance_scale"],
        disturbance_status=r["disturbance_status"],
        extrapolated=bool(r["extrapolated"]),
        warning=r["warning"],
        solver=r["solver"],
        seconds=r["seconds"],
        wrenches=None if r["wrenches"] is None else json.loads(r["wrenches"]),
        peak_joint_torque=r["peak_joint_torque"],
        joint_torque_ratio=r["joint_torque_ratio"],
        robust_grip_force=r["robust_grip_force"],
        robust_status=r["robust_status"] or "",
    )


class ResultStore:
    """A study's SQLite file. Use as a context manager or call :meth:`close`.

    Args:
        path: The database file; created with its folder if missing.
        batch: Commit after this many new rows (1 = every row).
    """

    def __init__(self, path: str | Path, *, batch: int = 1) -> None:
        self.path = Path(path)
        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise ProblemFileError(f"batch must be an integer >= 1, got {batch!r}")
        self.batch = batch
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.conn = sqlite3.connect(self.path, timeout=30.0)
        except (OSError, sqlite3.Error) as exn:  # a folder that cannot be written (issue 25)
            raise OutputError(f"cannot open the results database {path}: {exn}") from exn
        self.conn.row_factory = sqlite3.Row
        self._refuse_foreign(path)
        try:
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.executescript(SCHEMA)
            have = {r[1] for r in self.conn.execute("PRAGMA table_info(results)")}
            kinds = dict(COLUMNS)
            for name in ADDED_COLUMNS:
                if name not in have:
                    self.conn.execute(f"ALTER TABLE results ADD COLUMN {name} {kinds[name]}")
            self.conn.execute(
                "INSERT OR REPLACE INTO meta VALUES ('schema_version', ?)", (SCHEMA_VERSION,)
            )
            self.conn.commit()
        except sqlite3.DatabaseError as exn:
            self.conn.close()
            raise ProblemFileError(f"not a results database: {exn}", path=path) from exn
        self._pending = 0

    def _refuse_foreign(self, path: str | Path) -> None:
        """Refuse, without writing a byte, a database that is not a design study's.

        An existing ``results`` table must have this schema's columns (those of version 1
        at least); a database with other tables but no ``results`` is someone else's.
        """
        try:
            tables = {
                r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")
            }
            have = [r[1] for r in self.conn.execute("PRAGMA table_info(results)")]
        except sqlite3.DatabaseError as exn:
            self.conn.close()
            raise ProblemFileError(f"not a results database: {exn}", path=path) from exn
        reason = None
        if "results" in tables:
            missing = [n for n in _NAMES if n not in have and n not in ADDED_COLUMNS]
            if missing:
                reason = (
                    f"its 'results' table is not a design study's (columns {', '.join(have)}; "
                    f"missing {', '.join(missing)})"
                )
        elif tables:
            reason = f"it holds other tables ({', '.join(sorted(tables))}) and no 'results'"
        if reason:
            self.conn.close()
            raise ProblemFileError(
                f"refusing to write into this database: {reason}; the file is left untouched, "
                "give another --database",
                path=path,
            )

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Commit what is pending and close the file."""
        if self.conn is not None:
            self.conn.commit()
            self.conn.close()
            self.conn = None  # type: ignore[assignment]

    def keys(self) -> set[tuple[str, str]]:
        """Every stored ``(design_key, task_key)``."""
        return {(r[0], r[1]) for r in self.conn.execute("SELECT design_key, task_key FROM results")}

    def put(self, result: DesignResult) -> bool:
        """Insert a row unless its key is stored; True if inserted. Commits per ``batch``."""
        marks = ", ".join("?" for _ in _NAMES)
        cur = self.conn.execute(
            f"INSERT OR IGNORE INTO results ({', '.join(_NAMES)}) VALUES ({marks})",
            _row(result),
        )
        self._pending += cur.rowcount
        if self._pending >= self.batch:
            self.conn.commit()
            self._pending = 0
        return cur.rowcount == 1

    def get(self, keys: Iterable[tuple[str, str]]) -> list[DesignResult]:
        """Rows for ``keys`` in that order (missing keys are skipped)."""
        self.conn.commit()
        out = []
        for dk, tk in keys:
            row = self.conn.execute(
                "SELECT * FROM results WHERE design_key = ? AND task_key = ?", (dk, tk)
            ).fetchone()
            if row is not None:
                out.append(_result(row))
        return out

    def count(self) -> int:
        """Number of rows."""
        return int(self.conn.execute("SELECT COUNT(*) FROM results").fetchone()[0])
