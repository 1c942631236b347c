"""The Unitree G1 humanoid (robosuite-models MJCF) in MuJoCo and in pinocchio.

The robot is robosuite-models' G1: 23 actuated hinge joints (6 per leg, 1 waist yaw, 5 per arm),
35 kg, a free-floating base, and 4 contact spheres under each sole. The same MJCF file is loaded
by MuJoCo (the simulator) and by pinocchio (the kinematic model of the balance controller). The
MuJoCo scene adds what the thesis's robot had and the file lacks:

* a floor, and collision bits so that the robot touches the floor but not itself;
* 4 pressure sensors under each sole: a MuJoCo touch sensor on a small site around each
  corner sphere (the force-sensing resistors of Section 3.1.2, used by Eq. (67));
* position actuators (PD servos) on every joint instead of the file's torque motors, with force
  limits of the real G1 (hips and waist 88 N m, knees 139 N m, ankles 50 N m, arms 25 N m).

Conventions (DESIGN.md, traps): MuJoCo quaternions are (w, x, y, z) and pinocchio's (x, y, z, w);
MuJoCo's free-joint linear velocity is in the world frame, pinocchio's in the base frame; joints
are mapped by name, never by index. :meth:`Humanoid.pin_velocity` converts a MuJoCo ``qvel`` to
pinocchio's ``v``, and :meth:`Humanoid.com_jacobian_pin` returns pinocchio's CoM Jacobian in
MuJoCo's velocity coordinates so that the two can be compared entry by entry.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from core.errors import InvalidParameter, NotFound, ShapeMismatch

__all__ = [
    "G1_JOINTS",
    "SOLE_SIDES",
    "Humanoid",
    "StanceParams",
    "g1_mjcf_path",
    "build_scene_spec",
]

G1_JOINTS: tuple[str, ...] = (
    "l_leg_hip_pitch_joint", "l_leg_hip_roll_joint", "l_leg_hip_yaw_joint", "l_leg_knee_joint",
    "l_leg_ankle_pitch_joint", "l_leg_ankle_roll_joint",
    "r_leg_hip_pitch_joint", "r_leg_hip_roll_joint", "r_leg_hip_yaw_joint", "r_leg_knee_joint",
    "r_leg_ankle_pitch_joint", "r_leg_ankle_roll_joint",
    "torso_joint",
    "r_shoulder_pitch_joint", "r_shoulder_roll_joint", "r_shoulder_yaw_joint",
    "r_elbow_pitch_joint", "r_elbow_roll_joint",
    "l_shoulder_pitch_joint", "l_shoulder_roll_joint", "l_shoulder_yaw_joint",
    "l_elbow_pitch_joint", "l_elbow_roll_joint",
)  # fmt: skip
"""Actuated joints in the order of every joint vector ``q`` (23,) used in ``core.balance``."""

SOLE_SIDES: tuple[str, str] = ("l", "r")
FOOT_BODIES = {"l": "l_ankle_roll_link", "r": "r_ankle_roll_link"}
SENSORS_PER_SOLE = 4
_SENSOR_SITE_RADIUS = 0.012  # [m] touch-sensor volume around each corner sphere
_FORCE_LIMIT = {"hip": 88.0, "knee": 139.0, "ankle": 50.0, "torso": 88.0, "arm": 25.0}  # [N m]
_KP = {"hip": 600.0, "knee": 600.0, "ankle": 400.0, "torso": 400.0, "arm": 120.0}  # [N m / rad]
_KV = {"hip": 20.0, "knee": 20.0, "ankle": 12.0, "torso": 12.0, "arm": 4.0}  # [N m s / rad]
_JOINT_DAMPING = {"hip": 2.0, "knee": 2.0, "ankle": 1.0, "torso": 2.0, "arm": 0.5}  # [N m s]
_ARMATURE = {"hip": 0.05, "knee": 0.05, "ankle": 0.02, "torso": 0.05, "arm": 0.01}  # [kg m^2]
_ROBOT_CONTYPE, _FLOOR_CONTYPE = 2, 1


def g1_mjcf_path() -> Path:
    """Path of the G1 MJCF shipped by the ``robosuite-models`` wheel (without importing it).

    Raises:
        NotFound: robosuite-models is not installed.
    """
    spec = importlib.util.find_spec("robosuite_models")
    if spec is None or not spec.submodule_search_locations:
        raise NotFound("package 'robosuite-models' is not installed; it ships the G1 MJCF")
    path = Path(next(iter(spec.submodule_search_locations))) / "assets/robots/g1/robot.xml"
    if not path.is_file():
        raise NotFound(f"G1 model file {path} does not exist in robosuite-models")
    return path


def _joint_group(name: str) -> str:
    for group in ("hip", "knee", "ankle", "torso"):
        if group in name:
            return group
    return "arm"


def _add_sole_sensors(spec: mujoco.MjSpec) -> None:
    for side in SOLE_SIDES:
        foot = spec.body(FOOT_BODIES[side])
        spheres = [g for g in foot.geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE]
        if len(spheres) != SENSORS_PER_SOLE:
            raise NotFound(f"expected 4 sole spheres on {FOOT_BODIES[side]}, found {len(spheres)}")
        for k, sphere in enumerate(spheres):
            sphere.friction = [1.0, 0.005, 0.0001]
            name = f"{side}_sole_{k}"
            foot.add_site(name=name, pos=sphere.pos, size=[_SENSOR_SITE_RADIUS, 0, 0])
            spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_TOUCH,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=name)


def _replace_motors_by_servos(spec: mujoco.MjSpec) -> None:
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for name in G1_JOINTS:
        group = _joint_group(name)
        joint = spec.joint(name)
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=_KP[group], kv=_KV[group])
        act.ctrlrange = joint.range
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-_FORCE_LIMIT[group], _FORCE_LIMIT[group]]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.damping = [_JOINT_DAMPING[group], 0.0, 0.0]
        joint.armature = _ARMATURE[group]


def build_scene_spec(timestep: float = 1.0 / 480.0) -> mujoco.MjSpec:
    """The G1 standing scene: floor, sole touch sensors, position servos.

    Args:
        timestep: physics step [s], in (0, 0.01].

    Returns:
        An uncompiled ``mujoco.MjSpec``.

    Raises:
        InvalidParameter: timestep outside (0, 0.01].
    """
    if not 0.0 < timestep <= 0.01:
        raise InvalidParameter(f"timestep {timestep} s is outside (0, 0.01] s")
    spec = mujoco.MjSpec.from_file(str(g1_mjcf_path()))
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for geom in spec.geoms:
        if geom.contype or geom.conaffinity:
            geom.contype, geom.conaffinity = _ROBOT_CONTYPE, 0
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1],
                            contype=_FLOOR_CONTYPE, conaffinity=_ROBOT_CONTYPE,
                            friction=[1.0, 0.005, 0.0001], rgba=[0.8, 0.8, 0.8, 1])
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
    _add_sole_sensors(spec)
    _replace_motors_by_servos(spec)
    return spec


@dataclass(frozen=True)
class StanceParams:
    """A symmetric standing posture.

    Attributes:
        knee: knee flexion [rad]; hips and ankles pitch by -knee/2 so the soles stay level.
        hip_roll: hip abduction [rad] (left positive, right mirrored).
        elbow: elbow pitch [rad] (pi/2 hangs the forearm straight down).
        shoulder_roll: shoulder abduction [rad] (left positive, right mirrored).
    """

    knee: float = 0.5
    hip_roll: float = 0.0
    elbow: float = 1.2
    shoulder_roll: float = 0.15


class Humanoid:
    """The G1 in MuJoCo (``model``) and pinocchio (``pin_model``), joints mapped by name."""

    def __init__(self, timestep: float = 1.0 / 480.0) -> None:
        """Compile the scene and build the pinocchio model from the same MJCF file.

        Args:
            timestep: physics step [s].
        """
        self.model: mujoco.MjModel = build_scene_spec(timestep).compile()
        self.pin_model: pin.Model = pin.buildModelFromMJCF(str(g1_mjcf_path()))
        self.pin_data: pin.Data = self.pin_model.createData()
        self.joint_names = G1_JOINTS
        self.qpos_index = np.array([self.model.joint(n).qposadr[0] for n in G1_JOINTS])
        self.dof_index = np.array([self.model.joint(n).dofadr[0] for n in G1_JOINTS])
        self.pin_q_index = np.array([self._pin_joint(n).idx_q for n in G1_JOINTS])
        self.pin_v_index = np.array([self._pin_joint(n).idx_v for n in G1_JOINTS])
        self.lower = self.model.jnt_range[[self.model.joint(n).id for n in G1_JOINTS], 0].copy()
        self.upper = self.model.jnt_range[[self.model.joint(n).id for n in G1_JOINTS], 1].copy()
        self.mass = float(self.model.body_subtreemass[0])
        self.base_body = self.model.body("base").id
        self.sensor_sites = {s: [self.model.site(f"{s}_sole_{k}").id for k in range(4)]
                             for s in SOLE_SIDES}
        self.sensor_adr = {s: [self.model.sensor(f"{s}_sole_{k}").adr[0] for k in range(4)]
                           for s in SOLE_SIDES}

    def _pin_joint(self, name: str) -> pin.JointModel:
        if not self.pin_model.existJointName(name):
            raise NotFound(f"joint {name!r} is not in the pinocchio model")
        return self.pin_model.joints[self.pin_model.getJointId(name)]

    @property
    def njoints(self) -> int:
        """Number of actuated joints (23)."""
        return len(G1_JOINTS)

    # --- configuration conversions -------------------------------------------------------------
    def pin_configuration(self, qpos: np.ndarray) -> np.ndarray:
        """MuJoCo ``qpos`` (nq,) -> pinocchio ``q`` (nq,) (quaternion reordered, joints by name)."""
        qpos = self._check(qpos, self.model.nq, "qpos")
        q = np.zeros(self.pin_model.nq)
        q[:3] = qpos[:3]
        q[3:7] = qpos[[4, 5, 6, 3]]
        q[self.pin_q_index] = qpos[self.qpos_index]
        return q

    def pin_velocity(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """MuJoCo ``qvel`` (nv,) -> pinocchio ``v`` (nv,), base velocity in the base frame."""
        qvel = self._check(qvel, self.model.nv, "qvel")
        return self.mj_to_pin_velocity_map(qpos) @ qvel

    def mj_to_pin_velocity_map(self, qpos: np.ndarray) -> np.ndarray:
        """Matrix T (nv, nv) with v_pin = T qvel_mj at configuration ``qpos``."""
        qpos = self._check(qpos, self.model.nq, "qpos")
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, qpos[3:7])
        t = np.zeros((self.model.nv, self.model.nv))
        t[:3, :3] = rot.reshape(3, 3).T
        t[3:6, 3:6] = np.eye(3)
        t[self.pin_v_index, self.dof_index] = 1.0
        return t

    def qpos_from_joints(self, q: np.ndarray, base_pos: np.ndarray,
                         base_quat: np.ndarray | None = None) -> np.ndarray:
        """Assemble a MuJoCo ``qpos`` (nq,) from joints ``q`` (23,) [rad] and the base pose."""
        q = self._check(q, self.njoints, "q")
        qpos = np.zeros(self.model.nq)
        qpos[:3] = base_pos
        qpos[3:7] = (1.0, 0.0, 0.0, 0.0) if base_quat is None else base_quat
        qpos[self.qpos_index] = q
        return qpos

    # --- centre of mass, Eq. (54) --------------------------------------------------------------
    def com_mujoco(self, qpos: np.ndarray) -> np.ndarray:
        """Whole-body CoM (3,) [m] in the world frame by MuJoCo, Eq. (54)."""
        data = self._kinematics(qpos)
        return data.subtree_com[self.base_body].copy()

    def com_jacobian_mujoco(self, qpos: np.ndarray) -> np.ndarray:
        """CoM Jacobian (3, nv) by MuJoCo, w.r.t. MuJoCo's ``qvel``."""
        data = self._kinematics(qpos)
        jac = np.zeros((3, self.model.nv))
        mujoco.mj_jacSubtreeCom(self.model, data, jac, self.base_body)
        return jac

    def com_pin(self, qpos: np.ndarray) -> np.ndarray:
        """Whole-body CoM (3,) [m] by pinocchio from the same MuJoCo ``qpos``."""
        return pin.centerOfMass(self.pin_model, self.pin_data, self.pin_configuration(qpos)).copy()

    def com_jacobian_pin(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio's CoM Jacobian (3, nv), expressed w.r.t. MuJoCo's ``qvel``."""
        jac = pin.jacobianCenterOfMass(self.pin_model, self.pin_data, self.pin_configuration(qpos))
        return jac @ self.mj_to_pin_velocity_map(qpos)

    # --- standing ------------------------------------------------------------------------------
    def stance_joints(self, params: StanceParams = StanceParams()) -> np.ndarray:
        """Joint vector (23,) [rad] of a symmetric standing posture with level soles."""
        q = np.zeros(self.njoints)
        values = {"hip_pitch": -params.knee / 2, "knee": params.knee,
                  "ankle_pitch": -params.knee / 2, "elbow_pitch": params.elbow}
        for i, name in enumerate(G1_JOINTS):
            for key, value in values.items():
                if key in name:
                    q[i] = value
            sign = 1.0 if name.startswith("l_") else -1.0
            if "hip_roll" in name:
                q[i] = sign * params.hip_roll
            if "ankle_roll" in name:
                q[i] = -sign * params.hip_roll
            if "shoulder_roll" in name:
                q[i] = sign * params.shoulder_roll
        return q

    def standing_qpos(self, q: np.ndarray, clearance: float = 0.0) -> np.ndarray:
        """``qpos`` (nq,) with joints ``q`` (23,), the base high enough for the soles to touch.

        Args:
            q: joint vector (23,) [rad].
            clearance: height [m] of the lowest sole sphere's bottom above the floor.
        """
        qpos = self.qpos_from_joints(q, np.zeros(3))
        data = self._kinematics(qpos)
        bottoms = [data.site_xpos[i][2] - self._sphere_radius for s in SOLE_SIDES
                   for i in self.sensor_sites[s]]
        qpos[2] = clearance - min(bottoms)
        return qpos

    @cached_property
    def _sphere_radius(self) -> float:
        foot = self.model.body(FOOT_BODIES["l"]).id
        spheres = (self.model.geom_bodyid == foot) & (self.model.geom_type == 2)
        return float(self.model.geom_size[spheres, 0].max())

    # --- sole pressure sensors -----------------------------------------------------------------
    def sole_forces(self, data: mujoco.MjData) -> np.ndarray:
        """Normal forces (2, 4) [N] of the sole sensors (rows: left, right foot)."""
        return np.array([[data.sensordata[a] for a in self.sensor_adr[s]] for s in SOLE_SIDES])

    def sole_points(self, data: mujoco.MjData) -> np.ndarray:
        """World positions (2, 4, 3) [m] of the sole sensors' contact points (sphere bottoms)."""
        pts = np.array([[data.site_xpos[i] for i in self.sensor_sites[s]] for s in SOLE_SIDES])
        pts[..., 2] -= self._sphere_radius
        return pts

    # --- helpers -------------------------------------------------------------------------------
    def _kinematics(self, qpos: np.ndarray) -> mujoco.MjData:
        qpos = self._check(qpos, self.model.nq, "qpos")
        data = self._scratch
        data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        return data

    @cached_property
    def _scratch(self) -> mujoco.MjData:
        return mujoco.MjData(self.model)

    @staticmethod
    def _check(x: np.ndarray, n: int, name: str) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape != (n,):
            raise ShapeMismatch(f"{name} has shape {x.shape}; expected ({n},)")
        return x
