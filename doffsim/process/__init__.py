"""Demonstration processing: what each manipulation phase tells the planners (thesis ch. 5, §6.0.2).

For one :class:`~doffsim.segment.Segment` of a demonstration this computes:

* the **target body part** ``b`` (eq. 5.6, as corrected in DESIGN.md): of all
  the human's bodies except the grasping arms (hand, forearm *and* upper arm)
  of the human graspers of the segment (a robot grasper excludes nothing;
  DESIGN.md excludes the hand and forearm, but a two-handed grasp at the neck
  carries the upper arms along with the part too, so they would win for the
  same reason the hand would), the one whose origin has
  the smallest cumulative distance to the PPE part's origin over the
  *attached* frames of the segment, i.e. frames ``0 … changepoint``
  (inclusive). Ties go to the body listed first in
  :data:`doffsim.human.names.BODIES`. Body poses come from forward kinematics
  of the demonstrated human joint values.
* the PPE motion relative to ``b`` (eq. 5.7), ``T^b_ppe,i = (T^0_b,i)⁻¹ T^0_ppe,i``,
  and the **goal state**, its last value;
* the **neutral configuration** ``q_h0``: the human's joint values at the
  segment's first frame, and the posture the assisted person holds (the
  demonstration's first frame, the arms at the sides);
* the **purified motions** (eqs. 5.8, 5.9): transfer
  ``T_transfer,i = T^0_b,0 T^b_ppe,i`` (the PPE's world pose if the body stayed
  at its first pose) and support ``T_support,i = T^0_ppe,0 (T^b_ppe,i)⁻¹`` (the
  body's world pose if the PPE stayed at its first pose);
* the **removal/placement changepoint** (eq. 6.1,
  :mod:`~doffsim.process.changepoint`): the first frame at which the
  simulated PPE state is no longer "worn", or for a recorded demonstration
  without state channels the first frame at which the part has moved
  ``GEOMETRIC_MARGIN`` further from ``b`` than at the segment's start (``b`` is
  then first chosen over the whole segment, the changepoint found from it,
  and ``b`` chosen again over the frames up to the changepoint). Without a
  change it is the last index. The removal phase is frames
  ``0 … changepoint``, the placement phase ``changepoint … n_seg − 1``;
  they share the changepoint frame;
* the **critical points** of each phase (eqs. 6.2–6.9, DESIGN.md's sign fix):
  the phase's endpoints plus the interior frames at which the PPE part's
  world path ``t_ppe,i`` (as in the thesis) turns by more than ``eps_a`` or
  its velocity changes by more than ``eps_v``, one frame per run of
  consecutive such frames (:func:`~doffsim.process.critical_points.find_critical_points`);
* the **robot hold** (:mod:`~doffsim.process.hold`): the tools and grasp
  sites of Table 7.1, the item body they lie on and that body's
  demonstrated motion relative to ``b``, which both pipelines follow.

One module per step: :mod:`~doffsim.process.target_body`,
:mod:`~doffsim.process.changepoint`, :mod:`~doffsim.process.critical_points`,
:mod:`~doffsim.process.hold`; :mod:`~doffsim.process.processed` runs them
and holds the result, the :class:`ProcessedSegment` that the pipelines take
and nothing older.

All indices in a :class:`ProcessedSegment` are *within the segment*: index 0
is the segment's ``start_index`` frame of the demonstration. Transforms are
4×4 homogeneous matrices, positions in metres.
"""

from doffsim.process.hold import RobotHold
from doffsim.process.processed import (
    ProcessedSegment,
    Purified,
    process_demonstration,
    process_segment,
    purify_motion,
)

__all__ = [
    "ProcessedSegment",
    "Purified",
    "RobotHold",
    "process_demonstration",
    "process_segment",
    "purify_motion",
]
