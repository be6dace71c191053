"""Pictures people would rather look at than read.

Rerun recordings of scenes over time (:mod:`~doffsim.viz.record`),
offscreen frames (:mod:`~doffsim.viz.render`), side-by-side MP4 videos
(:mod:`~doffsim.viz.video`) and figures: stance-grid maps, optimiser
histories (:mod:`~doffsim.viz.plots`).
"""
