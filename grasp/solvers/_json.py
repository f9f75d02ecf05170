"""Plain JSON values of solver results (shared by the Solution's records and their parts)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def json_value(x: Any, zero: float = 0.0) -> Any:
    """Plain JSON value: floats, lists, None (non-finite floats become None).

    Floats with ``|x| <= zero`` print as ``0.0`` (solver noise below the check tolerance);
    ``-0.0`` always prints as ``0.0``.
    """
    if x is None:
        return None
    if isinstance(x, np.ndarray):
        return [json_value(v, zero) for v in x.tolist()]
    if isinstance(x, list | tuple):
        return [json_value(v, zero) for v in x]
    if isinstance(x, bool | str):
        return x
    if isinstance(x, int | np.integer):
        return int(x)
    v = float(x)
    if not math.isfinite(v):
        return None
    return 0.0 if abs(v) <= zero else v
