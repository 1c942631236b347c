"""Balance while imitating (thesis Section 3.1): tracks, retargeting, ZMP, task-priority control.

Notation and conventions, used the same way in every module here:

* world frame x forward, y left, z up; the ground is z = 0; quaternions (w, x, y, z);
* q (23,) the G1's actuated joints in the order :data:`core.sim.humanoid.G1_JOINTS` [rad];
  q_d the demonstrated (retargeted) joints, q_r the robot's reference;
* the support polygon is the convex hull of the sole sensors in contact; the most stable point
  (MSP) its centre; d(MSP) the largest distance from the MSP to its boundary;
* ZMP by the inverted pendulum (Eqs. (55)-(57)) or as the CoP of the sole sensors (Eq. (67)).
"""

from core.balance.controller import BalanceController, BalanceGains
from core.balance.playback import FallRule, Rollout, com_acceleration, play_references
from core.balance.retarget import (
    CALIBRATION,
    JointGroup,
    Retargeter,
    compose,
    decompose,
    joint_groups,
    smooth_joints,
)
from core.balance.skeleton import MOTIONS, TRACKER_FPS, body_poses, demonstrate
from core.balance.squat import FALL_MARGIN, SquatDepth, deepest_squat, fall_rule, squat_pose
from core.balance.task_priority import (
    CoMReference,
    FeetFixedJacobians,
    augmented_jacobian,
    feet_fixed_jacobians,
    nullspace_projector,
    pole_placement_gains,
    task_priority_velocity,
)
from core.balance.tracks import (
    PARTS,
    SkeletonTracks,
    tracks_from_csv,
    tracks_from_json,
    tracks_to_csv,
    tracks_to_json,
    validate_tracks,
)
from core.balance.zmp import (
    GRAVITY,
    LOADED_FORCE,
    center_of_pressure,
    distance_outside,
    inside_polygon,
    pendulum_inverse,
    pendulum_zmp,
    polygon_center,
    polygon_radius,
    project_to_polygon,
    support_in_force,
    support_polygon,
)

__all__ = [
    "BalanceController", "BalanceGains",
    "FallRule", "Rollout", "com_acceleration", "play_references",
    "FALL_MARGIN", "SquatDepth", "deepest_squat", "fall_rule", "squat_pose",
    "CALIBRATION", "JointGroup", "Retargeter", "compose", "decompose", "joint_groups",
    "smooth_joints",
    "MOTIONS", "TRACKER_FPS", "body_poses", "demonstrate",
    "CoMReference", "FeetFixedJacobians", "augmented_jacobian", "feet_fixed_jacobians",
    "nullspace_projector", "pole_placement_gains", "task_priority_velocity",
    "PARTS", "SkeletonTracks", "tracks_from_csv", "tracks_from_json", "tracks_to_csv",
    "tracks_to_json", "validate_tracks",
    "GRAVITY", "LOADED_FORCE", "center_of_pressure", "distance_outside", "inside_polygon",
    "pendulum_inverse", "pendulum_zmp",
    "polygon_center", "polygon_radius", "project_to_polygon", "support_in_force",
    "support_polygon",
]  # fmt: skip
