"""The patch-outgrows-fingertip warning of the batch API: once per batch, naming the rows."""

import warnings

import numpy as np
import pytest

from grasp.contact.fingertips import Hemisphere
from grasp.errors import PlausibilityWarning
from grasp.grasping.problem import pinch
from grasp.solvers import solve
from grasp.solvers.batch import solve_batch, solve_contact_sets

TIP = Hemisphere(0.004, "RTV 23")
BIG = [0, 0, -2, 0.3, 0, 0]  # needs about 60 N per finger: disk radius 5.3 mm > R = 4 mm
SMALL = [0, 0, -2, 0.001, 0, 0]


def _pinch(w):
    return pinch(0.04, model="power_law", fingertip=TIP, friction=0.8, wrench=w)


def _caught(fn):
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        out = fn()
    return out, [w for w in got if issubclass(w.category, PlausibilityWarning)]


def _sets(loads):
    p = _pinch(BIG)
    n = len(loads)
    P = np.array([[c.point_world for c in p.contacts]] * n)
    R = np.array([[c.frame_world for c in p.contacts]] * n)
    return solve_contact_sets(p, P, R, np.array(loads, dtype=float))


def test_solve_warns_per_contact_and_the_batch_once():
    _, one = _caught(lambda: solve(_pinch(BIG)))
    assert len(one) == 2  # one per finger, as before
    sols, got = _caught(lambda: solve_batch([_pinch(BIG), _pinch(SMALL), _pinch(BIG)]))
    assert [s.status for s in sols] == ["optimal"] * 3
    assert len(got) == 1
    text = str(got[0].message)
    assert text.startswith("solve_batch: in 2 of 3 solved rows")
    assert "row 0:" in text and "row 2:" in text and "row 1:" not in text
    assert "contact 'left' half-width 5.28 mm" in text and "R = 4 mm" in text
    assert got[0].filename == __file__  # points at the caller


def test_solve_contact_sets_warns_once_naming_the_rows():
    res, got = _caught(lambda: _sets([SMALL, BIG, SMALL, BIG]))
    assert list(res.status) == ["optimal"] * 4
    assert len(got) == 1
    text = str(got[0].message)
    assert text.startswith("solve_contact_sets: in 2 of 4 solved rows")
    assert "row 1:" in text and "row 3:" in text and "row 0:" not in text and "row 2:" not in text
    # the rows named are exactly those whose disk exceeds the fingertip
    fz = res.wrenches_local[:, 0, :, 2].max(axis=1)
    assert ((TIP.law.c * fz**TIP.gamma) > TIP.radius).tolist() == [False, True, False, True]


def test_a_long_batch_names_five_rows_and_counts_the_rest():
    _, got = _caught(lambda: _sets([BIG] * 8))
    assert len(got) == 1
    text = str(got[0].message)
    assert "in 8 of 8 solved rows" in text and text.endswith("and 3 more rows")
    assert "row 4:" in text and "row 5:" not in text


@pytest.mark.parametrize("batchfn", ["solve_batch", "solve_contact_sets"])
def test_no_warning_when_every_patch_fits(batchfn):
    if batchfn == "solve_batch":
        _, got = _caught(lambda: solve_batch([_pinch(SMALL)] * 3))
    else:
        _, got = _caught(lambda: _sets([SMALL] * 3))
    assert got == []
