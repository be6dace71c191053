"""Inverse kinematics and where the person stands (thesis eq. 5.10).

Baxter's arms (:mod:`~doffsim.ik.arm`, mink with doffsim's limits and QP,
:mod:`~doffsim.ik.limits`, :mod:`~doffsim.ik.qp`), many chains of one arm at
once (:mod:`~doffsim.ik.batch`, with :mod:`~doffsim.ik.box_qp` and
:mod:`~doffsim.ik.clearance`), the person's hands (:mod:`~doffsim.ik.human`)
and whole body (:mod:`~doffsim.ik.human_body`), the arms' reachability map
(:mod:`~doffsim.ik.reachability`) and the stance search built on them: its
grid (:mod:`~doffsim.ik.stance_grid`), its targets
(:mod:`~doffsim.ik.stance_targets`), closest fits
(:mod:`~doffsim.ik.closest_fit`) and the search
(:mod:`~doffsim.ik.stance_search`).
"""
