"""Assistance planning: the transfer and support pipelines (thesis ch. 5-6).

Each takes a :class:`~doffsim.process.ProcessedSegment` and nothing older:
:mod:`~doffsim.pipelines.transfer` (the robot takes the item off a still
person) and :mod:`~doffsim.pipelines.support` (the robot holds it, the
person moves out), each built, then solved by the shooting optimiser
(their costs: :mod:`~doffsim.pipelines.transfer_cost`,
:mod:`~doffsim.pipelines.support_cost`), then turned into a
:class:`~doffsim.plan.Plan`. What both share is in
:mod:`~doffsim.pipelines.common`; their parts: the robot's approach
(:mod:`~doffsim.pipelines.approach`), the carry clear of the person
(:mod:`~doffsim.pipelines.departure`, :mod:`~doffsim.pipelines.transfer_placement`,
:mod:`~doffsim.pipelines.support_robot`), retiming
(:mod:`~doffsim.pipelines.retime`), the contact-free planning model
(:mod:`~doffsim.pipelines.planning_model`) and capsule distances
(:mod:`~doffsim.pipelines.capsules`).
"""
