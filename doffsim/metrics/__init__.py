"""Evaluation metrics of doffing motions (thesis chapters 4–6).

The functions here work on plain arrays (distances, scores, Jacobians, poses);
the scene wrappers that extract those from a MuJoCo simulation live elsewhere.
``scene_metrics`` holds the wrappers of λ, E and MS for a scene and a trajectory;
``balance`` whether the person can stand (the centre of mass over the feet).
FD (eq. 4.1) is measured between surfaces: ``face_region`` samples the face
region's surface and measures it against the hands' geometry
(``surface_distance``); ``depth_sensor`` simulates a Kinect v2 measuring it;
``series`` keeps the per-frame series λ and E sum over.
"""

from doffsim.metrics.balance import BALANCE_MARGIN, BalanceCheck, BodyBalance
from doffsim.metrics.depth_sensor import (
    SENSORS,
    DepthSensor,
    SensedDistances,
    depth_sensor,
    sensed_face_distances,
)
from doffsim.metrics.deviation import (
    ORTHONORMAL_TOL,
    ClosureResidual,
    closure_residual,
    curvature_deviation,
    pose_deviation,
    turning_angles,
)
from doffsim.metrics.effort import DEFAULT_EPS_E, EFFORT_RATE_HZ, effort_score
from doffsim.metrics.face_region import (
    FACE_SPACING,
    FaceRegion,
    face_surface_distances,
    sample_face_region,
)
from doffsim.metrics.hands_to_face import (
    DEFAULT_EPS_D,
    HANDS_TO_FACE_RATE_HZ,
    UniformSeries,
    face_hand_distances,
    hands_to_face_score,
    resample_uniform,
)
from doffsim.metrics.legibility import goal_posterior, legibility
from doffsim.metrics.manipulability import manipulability, manipulability_sum
from doffsim.metrics.scene_metrics import (
    EFFORT_METHODS,
    JACOBIAN_ROWS,
    effort_from_trajectory,
    effort_series,
    efforts_from_trajectory,
    hands_to_face_from_trajectory,
    hands_to_face_series,
    robot_manipulability,
    robot_manipulability_sum,
)
from doffsim.metrics.score import candidate_score
from doffsim.metrics.series import MotionSeries, measure_motion
from doffsim.metrics.surface_distance import EXACT_GEOM_TYPES, point_geom_distances

__all__ = [
    "BALANCE_MARGIN",
    "DEFAULT_EPS_D",
    "DEFAULT_EPS_E",
    "EFFORT_METHODS",
    "EFFORT_RATE_HZ",
    "EXACT_GEOM_TYPES",
    "FACE_SPACING",
    "HANDS_TO_FACE_RATE_HZ",
    "JACOBIAN_ROWS",
    "ORTHONORMAL_TOL",
    "SENSORS",
    "BalanceCheck",
    "BodyBalance",
    "ClosureResidual",
    "DepthSensor",
    "FaceRegion",
    "MotionSeries",
    "SensedDistances",
    "UniformSeries",
    "candidate_score",
    "closure_residual",
    "curvature_deviation",
    "depth_sensor",
    "effort_from_trajectory",
    "effort_score",
    "effort_series",
    "efforts_from_trajectory",
    "face_hand_distances",
    "face_surface_distances",
    "goal_posterior",
    "hands_to_face_from_trajectory",
    "hands_to_face_score",
    "hands_to_face_series",
    "legibility",
    "manipulability",
    "manipulability_sum",
    "measure_motion",
    "point_geom_distances",
    "pose_deviation",
    "resample_uniform",
    "robot_manipulability",
    "robot_manipulability_sum",
    "sample_face_region",
    "sensed_face_distances",
    "turning_angles",
]
