"""The multiplier slots of a contact in the batched polish (pure Python, no numba).

:mod:`grasp.solvers.engine.kkt` (NumPy) and its compiled kernel
:mod:`grasp.solvers.engine._kkt_nb` (numba) both lay out a contact's limits this way; the
constants live here so that neither module imports the other at load time.
"""

from __future__ import annotations

#: Limits (multiplier slots) per contact: the limit surface, the tipping limits on ``m_x``
#: and ``m_y``, then the eight coupling rows (:data:`COUPLING` on).
LIMITS = 11

#: First limit slot of the coupling rows, in the order of
#: :data:`grasp.contact.patch.COUPLING_SIGNS`.
COUPLING = 3
