"""doffsim: a MuJoCo testbed for robot-assisted doffing of personal protective equipment.

A Baxter dual-arm robot helps a simulated health worker take off PPE; doffsim
scores assisted and unassisted doffing on hands-to-face distance and effort
(REBA/RULA), after Ramirez et al.'s framework (see DESIGN.md).
"""

import os as _os
import sys as _sys

# MuJoCo picks its OpenGL backend when it is first imported. doffsim runs
# headless (experiments on servers), so without a display it asks for EGL
# unless the user chose a backend; this must run before `import mujoco`.
if (
    "MUJOCO_GL" not in _os.environ
    and _sys.platform.startswith("linux")
    and not _os.environ.get("DISPLAY")
    and not _os.environ.get("WAYLAND_DISPLAY")
):
    _os.environ["MUJOCO_GL"] = "egl"

from doffsim.context import RunContext
from doffsim.demo import (
    Demonstration,
    Subject,
    load_demonstration,
    save_demonstration,
    simulated_subjects,
)
from doffsim.demo.behaviour import Behaviour, FaceTouch, ItemBehaviour, draw_behaviour
from doffsim.demo.behaviour_rates import BehaviourRates, load_behaviour_rates
from doffsim.demo.face_touch import TouchRecord
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.techniques import TECHNIQUES
from doffsim.ergonomics import (
    PostureExtractor,
    RebaCostField,
    RebaPosture,
    RebaResult,
    RulaPosture,
    RulaResult,
    posture_from_qpos,
    reba,
    rula,
    smoothed_reba_cost,
)
from doffsim.errors import DoffsimError, InvalidValueError, ModelError, UnknownNameError
from doffsim.evaluate import choose, choose_plan, evaluated, score_execution, score_motion
from doffsim.execute.execution import Execution, execute_plan
from doffsim.execute.safety import SafetyReport
from doffsim.human import Anthropometry, build_human, build_human_spec
from doffsim.metrics import (
    BalanceCheck,
    BodyBalance,
    DepthSensor,
    MotionSeries,
    candidate_score,
    closure_residual,
    effort_from_trajectory,
    effort_score,
    face_hand_distances,
    hands_to_face_from_trajectory,
    hands_to_face_score,
    legibility,
    manipulability,
    manipulability_sum,
    measure_motion,
    pose_deviation,
    robot_manipulability,
    robot_manipulability_sum,
    sample_face_region,
    turning_angles,
)
from doffsim.pipelines.support import build_support, solve_support, support_plan
from doffsim.pipelines.transfer import build_transfer, solve_transfer, transfer_plan
from doffsim.plan import ExecutionChecks, Plan, Scores, load_plan, save_plan
from doffsim.planner import PlannerSettings, plan_demonstration, plan_segment
from doffsim.ppe import PPE_ITEMS
from doffsim.ppe.state import ppe_state
from doffsim.process import ProcessedSegment, RobotHold, process_demonstration
from doffsim.scene.build import Scene, build_scene, build_scene_spec
from doffsim.scene.handle import SceneHandle
from doffsim.segment import segment_demonstration
from doffsim.stance import Stance
from doffsim.study import PairedComparison, StudyConfig, StudyRow, compare_paired, run_study
from doffsim.viz.render import render_image
from doffsim.viz.video import demonstration_clip, execution_clip, write_side_by_side

__version__ = "0.1.0"

__all__ = [
    "PPE_ITEMS",
    "TECHNIQUES",
    "Anthropometry",
    "BalanceCheck",
    "Behaviour",
    "BehaviourRates",
    "BodyBalance",
    "Demonstration",
    "DepthSensor",
    "DoffsimError",
    "Execution",
    "ExecutionChecks",
    "FaceTouch",
    "InvalidValueError",
    "ItemBehaviour",
    "ModelError",
    "MotionSeries",
    "PairedComparison",
    "Plan",
    "PlannerSettings",
    "PostureExtractor",
    "ProcessedSegment",
    "RebaCostField",
    "RebaPosture",
    "RebaResult",
    "RobotHold",
    "RulaPosture",
    "RulaResult",
    "RunContext",
    "SafetyReport",
    "Scene",
    "SceneHandle",
    "Scores",
    "Stance",
    "StudyConfig",
    "StudyRow",
    "Subject",
    "TouchRecord",
    "UnknownNameError",
    "__version__",
    "build_human",
    "build_human_spec",
    "build_scene",
    "build_scene_spec",
    "build_support",
    "build_transfer",
    "candidate_score",
    "choose",
    "choose_plan",
    "closure_residual",
    "compare_paired",
    "demonstration_clip",
    "draw_behaviour",
    "effort_from_trajectory",
    "effort_score",
    "evaluated",
    "execute_plan",
    "execution_clip",
    "face_hand_distances",
    "generate_demonstration",
    "hands_to_face_from_trajectory",
    "hands_to_face_score",
    "legibility",
    "load_behaviour_rates",
    "load_demonstration",
    "load_plan",
    "manipulability",
    "manipulability_sum",
    "measure_motion",
    "plan_demonstration",
    "plan_segment",
    "pose_deviation",
    "posture_from_qpos",
    "ppe_state",
    "process_demonstration",
    "reba",
    "render_image",
    "robot_manipulability",
    "robot_manipulability_sum",
    "rula",
    "run_study",
    "sample_face_region",
    "save_demonstration",
    "save_plan",
    "score_execution",
    "score_motion",
    "segment_demonstration",
    "simulated_subjects",
    "smoothed_reba_cost",
    "solve_support",
    "solve_transfer",
    "support_plan",
    "transfer_plan",
    "turning_angles",
    "write_side_by_side",
]
