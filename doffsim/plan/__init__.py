"""Robot-assisted doffing plans: :class:`Plan`, its typed results and its files.

:mod:`~doffsim.plan.plan` holds the plan (what the person and the robot do
in one segment), :mod:`~doffsim.plan.scores` what its execution scored and
achieved, :mod:`~doffsim.plan.io` its ``.npz`` files.
"""

from doffsim.plan.io import load_plan, save_plan
from doffsim.plan.plan import ROBOT_JOINTS, VARIANTS, Plan
from doffsim.plan.scores import ExecutionChecks, Scores

__all__ = ["ROBOT_JOINTS", "VARIANTS", "ExecutionChecks", "Plan", "Scores", "load_plan",
           "save_plan"]
