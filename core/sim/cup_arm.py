"""A 7-DOF arm of the KUKA LWR / iiwa class holding a cup (thesis Sec. 4.4), MuJoCo + pinocchio.

No iiwa ships in the installed packages (robosuite-models has G1, H1, Z1, ... but not robosuite's
iiwa), so the arm is built here: ``assets/cup_arm.xml`` has the iiwa 14's link lengths (0.36 m
base to shoulder, 0.42 m to the elbow, 0.40 m to the wrist, 0.126 m to the flange), its joint
axes (z, y, z, -y, z, y, z) and joint limits, and approximate link masses. The one MJCF file is
loaded by MuJoCo (the scene) and by pinocchio (``pin.buildModelFromMJCF``, the kinematics of the
IK); joints are matched by name. tests/sim/test_cup_arm.py checks that both give the same cup
pose at random configurations.

The cup (radius 0.04 m, inner height 0.10 m) is held 0.10 m in front of the flange with its axis
along the flange's -x. Frame ``cup`` is the centre of the cup's bottom, z along the cup's axis.
The arm carries it upright: the IK tracks the cup's position and keeps its orientation at
R_world_cup = I (6-D task, damped least squares, one redundant DOF pulled towards a rest
posture in the null space), so the cup only translates, as the slosh model
(:mod:`core.sim.slosh`) assumes.

The arm as a plant (:meth:`CupArm.execute`). A commanded joint path is not executed
kinematically: MuJoCo integrates the arm's rigid-body dynamics (1 ms steps, the rate of KUKA's
FRI interface) under joint servos

    tau = clip(tau_ff + kp (q_ref - q) + kd (q'_ref - q'), -tau_max, tau_max),

tau_ff the inverse dynamics of the reference (:meth:`CupArm.path_dynamics`, Bobrow's
decomposition tau_ff = A s'' + B s'^2 + D s' + G along a path q(s)), kp = M_ii omega_c^2,
kd = 2 zeta_c M_ii omega_c with M_ii the joint-space inertia (armature included) at
:data:`REST_POSTURE` (:class:`ServoGains`: omega_c = 2 pi 10 Hz, zeta_c = 1, a stiff
position-controlled industrial joint; a stated choice). The torque limits tau_max are the
iiwa 14 R820's (:data:`IIWA14_TORQUE_LIMIT`), so a commanded jump in speed cannot be executed
in zero time: the arm lags and catches up with the accelerations its motors can give. What the
liquid feels is read off the cup's accelerometer (site ``cup``: the specific force a - g in the
cup's frame, so a tilt of the cup while the servos lag is included). The joint velocity limits
(:data:`IIWA14_VELOCITY_LIMIT`) are checked on the executed motion (:attr:`ArmRun.velocity_ratio`):
the real robot would stop with a safety fault. KUKA publishes no joint acceleration limits for
the iiwa; acceleration is bounded by the torques through the dynamics, M(q) q'' = tau - h(q, q').
The link masses are approximate (module docstring above); the cup holds 0.47 kg of water.
Not modelled: the iiwa's joint elasticity (harmonic drives, torque sensors), friction beyond
the MJCF's viscous joint damping (0.5 N m s/rad), the true reflected rotor inertias (armature
0.1 kg m^2 on every joint, a round figure), and the sloshing mass's reaction on the arm.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np
import pinocchio as pin

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.sim.cup_arm_ik import IkResult, cup_ik

__all__ = [
    "CUP_ARM_JOINTS",
    "CUP_ARM_TIMESTEP",
    "IIWA14_TORQUE_LIMIT",
    "IIWA14_VELOCITY_LIMIT",
    "ArmRun",
    "CupArm",
    "IkResult",
    "PathDynamics",
    "ServoGains",
    "cup_arm_mjcf_path",
]

CUP_ARM_JOINTS: tuple[str, ...] = ("a1", "a2", "a3", "a4", "a5", "a6", "a7")
"""Joint names in the order of every joint vector q (7,)."""

CUP_ARM_TIMESTEP = 0.001
"""[s] the MJCF's MuJoCo step: :meth:`CupArm.execute` runs one reference sample per step."""

REST_POSTURE = np.array([0.0, 0.915, 0.0, -1.812, 0.0, -1.156, 0.0])
"""[rad] elbow up, cup upright at (0.72, 0, 0.25) m: the null-space target and IK seed."""


IIWA14_TORQUE_LIMIT = np.array([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])
"""[N m] maximum joint torques of the KUKA LBR iiwa 14 R820 (KUKA, "Sensitive robotics LBR
iiwa" brochure, p. 30, as quoted by Drake's iiwa_description); the MJCF actuators' forcerange."""

IIWA14_VELOCITY_LIMIT = np.deg2rad([85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0])
"""[rad/s] maximum joint speeds of the KUKA LBR iiwa 14 R820 (KUKA data sheet: 85, 85, 100,
75, 130, 135, 135 deg/s; the same in Drake's and ROS's iiwa 14 models)."""


def cup_arm_mjcf_path() -> Path:
    """Path of the arm's MJCF file."""
    return Path(__file__).with_name("assets") / "cup_arm.xml"


@dataclass(frozen=True)
class ServoGains:
    """Joint servo tuning: every joint a critically damped second-order loop (module docstring).

    Attributes:
        bandwidth_hz: natural frequency omega_c / (2 pi) of each joint's loop [Hz].
        damping_ratio: zeta_c of each loop (dimensionless).
    """

    bandwidth_hz: float = 10.0
    damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.bandwidth_hz) and 0 < self.bandwidth_hz <= 100):
            raise InvalidParameter(f"bandwidth_hz must be in (0, 100] Hz, got {self.bandwidth_hz}")
        if not (np.isfinite(self.damping_ratio) and self.damping_ratio > 0):
            raise InvalidParameter(f"damping_ratio must be > 0, got {self.damping_ratio}")


@dataclass(frozen=True)
class PathDynamics:
    """Inverse dynamics along a joint path q(s): tau = A s'' + B s'^2 + D s' + G (Bobrow 1985).

    Attributes:
        a: (P, 7) M(q) dq/ds [N m s^2].
        b: (P, 7) M(q) d2q/ds2 + C(q, dq/ds) dq/ds [N m s^2].
        d: (P, 7) joint damping times dq/ds [N m s].
        g: (P, 7) gravity torques [N m].
    """

    a: np.ndarray
    b: np.ndarray
    d: np.ndarray
    g: np.ndarray

    def torque(self, s_dot: np.ndarray, s_ddot: np.ndarray, index: np.ndarray) -> np.ndarray:
        """tau_ff (..., 7) [N m] at path samples ``index`` (...,) with rates s' and s'' (...,)."""
        sd, sdd = np.asarray(s_dot)[..., None], np.asarray(s_ddot)[..., None]
        return self.a[index] * sdd + self.b[index] * sd**2 + self.d[index] * sd + self.g[index]


@dataclass(frozen=True)
class ArmRun:
    """K executed arm motions, sampled after each of T MuJoCo steps (step dt = 1 ms).

    Attributes:
        q: (K, T, 7) joint angles [rad].
        qd: (K, T, 7) joint velocities [rad/s].
        torque: (K, T, 7) motor torques during each step [N m].
        specific_force: (K, T, 3) accelerometer of the cup, a - g in the cup's frame, during
            each step [m/s^2] (reads (0, 0, 9.81) at rest, upright).
        cup_position: (K, T, 3) the cup's bottom centre [m], at the start of each step.
        cup_axis: (K, T, 3) the cup's axis in the world, at the start of each step.
    """

    q: np.ndarray
    qd: np.ndarray
    torque: np.ndarray
    specific_force: np.ndarray
    cup_position: np.ndarray
    cup_axis: np.ndarray

    @property
    def velocity_ratio(self) -> np.ndarray:
        """(K,) max over time and joints of |q'| / the iiwa 14's velocity limit."""
        return np.max(np.abs(self.qd) / IIWA14_VELOCITY_LIMIT, axis=(1, 2))

    @property
    def torque_ratio(self) -> np.ndarray:
        """(K,) max over time and joints of |tau| / the torque limit (1: saturated)."""
        return np.max(np.abs(self.torque) / IIWA14_TORQUE_LIMIT, axis=(1, 2))

    @property
    def tilt(self) -> np.ndarray:
        """(K, T) angle between the cup's axis and the vertical [rad]."""
        return np.arccos(np.clip(self.cup_axis[..., 2], -1.0, 1.0))


@dataclass(frozen=True)
class CupArm:
    """The arm in both engines.

    Attributes:
        gains: the joint servos' tuning (written into the MuJoCo model's actuators).
        model: the MuJoCo model.
        pin_model: the pinocchio model of the same file.
    """

    gains: ServoGains = field(default_factory=ServoGains)
    model: mujoco.MjModel = field(init=False)
    pin_model: pin.Model = field(init=False)

    def __post_init__(self) -> None:
        path = str(cup_arm_mjcf_path())
        model = mujoco.MjModel.from_xml_path(path)
        object.__setattr__(self, "model", model)
        pm = pin.buildModelFromMJCF(path)
        names = [pm.names[i] for i in range(1, pm.njoints)]
        if names != list(CUP_ARM_JOINTS):
            raise InvalidData(f"pinocchio joints {names} differ from {CUP_ARM_JOINTS}")
        object.__setattr__(self, "pin_model", pm)
        kp, kd = self.servo_gains
        model.actuator_biasprm[:, 1] = -kp
        model.actuator_biasprm[:, 2] = -kd

    @property
    def servo_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """Servo gains kp (7,) [N m/rad] and kd (7,) [N m s/rad] (module docstring)."""
        data = mujoco.MjData(self.model)
        data.qpos[self._mj_qpos] = REST_POSTURE
        mujoco.mj_forward(self.model, data)
        mass = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, data, mass)
        inertia = np.diag(mass)[self._mj_qpos]
        w = 2.0 * np.pi * self.gains.bandwidth_hz
        return inertia * w**2, 2.0 * self.gains.damping_ratio * inertia * w

    @property
    def timestep(self) -> float:
        """MuJoCo step [s] of :meth:`execute`."""
        return float(self.model.opt.timestep)

    def path_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> PathDynamics:
        """Inverse dynamics terms along a joint path (MuJoCo's mj_inverse, armature included).

        Args:
            q: (P, 7) joint path [rad] at path parameters s_p.
            dq: (P, 7) dq/ds [rad].
            ddq: (P, 7) d2q/ds2 [rad].

        Returns:
            A, B, D, G such that tau_ff = A s'' + B s'^2 + D s' + G.

        Raises:
            ShapeMismatch: the three arrays are not all (P, 7).
        """
        q, dq, ddq = (np.asarray(a, float) for a in (q, dq, ddq))
        if q.ndim != 2 or q.shape[1] != 7 or dq.shape != q.shape or ddq.shape != q.shape:
            raise ShapeMismatch(f"q, dq, ddq must all be (P, 7), got {q.shape}, {dq.shape}, "
                                f"{ddq.shape}")
        zero = np.zeros(7)
        g, a, bd = (self._inverse(q, *va) for va in ((zero, zero), (zero, dq), (dq, ddq)))
        d = self.model.dof_damping[self._mj_qpos] * dq
        return PathDynamics(a - g, bd - g - d, d, g)

    def _inverse(self, q: np.ndarray, v: np.ndarray, acc: np.ndarray) -> np.ndarray:
        data = mujoco.MjData(self.model)
        out = np.empty_like(q)
        v, acc = np.broadcast_to(v, q.shape), np.broadcast_to(acc, q.shape)
        for k in range(len(q)):
            data.qpos[self._mj_qpos], data.qvel[self._mj_qpos] = q[k], v[k]
            data.qacc[self._mj_qpos] = acc[k]
            mujoco.mj_inverse(self.model, data)
            out[k] = data.qfrc_inverse[self._mj_qpos]
        return out

    def execute(self, q_ref: np.ndarray, qd_ref: np.ndarray, tau_ff: np.ndarray,
                q0: np.ndarray, threads: int = 1) -> ArmRun:
        """Run the arm under its servos along K references, from rest (module docstring).

        Step i (i = 0 .. T - 1) holds ctrl_i = tau_ff_i + kp q_ref_i + kd q'_ref_i, so the
        motor torque is clip(tau_ff + kp (q_ref - q) + kd (q'_ref - q'), +-tau_max).

        Args:
            q_ref: (K, T, 7) joint reference [rad].
            qd_ref: (K, T, 7) its velocity [rad/s].
            tau_ff: (K, T, 7) feed-forward torques [N m].
            q0: (K, 7) or (7,) initial joint angles, at rest [rad].
            threads: MuJoCo rollout threads, one MjData each (at most K are used; the
                rollouts are independent, so any number gives the same result).

        Returns:
            The executed motions.

        Raises:
            ShapeMismatch: inconsistent shapes.
            InvalidParameter: threads < 1.
        """
        q_ref, qd_ref, tau_ff = (np.asarray(a, float) for a in (q_ref, qd_ref, tau_ff))
        if q_ref.ndim != 3 or q_ref.shape[2] != 7 or qd_ref.shape != q_ref.shape \
                or tau_ff.shape != q_ref.shape:
            raise ShapeMismatch(f"q_ref, qd_ref, tau_ff must all be (K, T, 7), got "
                                f"{q_ref.shape}, {qd_ref.shape}, {tau_ff.shape}")
        if threads < 1:
            raise InvalidParameter(f"threads must be >= 1, got {threads}")
        k = len(q_ref)
        q0 = np.broadcast_to(np.asarray(q0, float), (k, 7))
        ctrl = self.servo_ctrl(q_ref, qd_ref, tau_ff)
        threads = min(threads, k)
        state, sensors = mujoco.rollout.rollout(
            self.model, [mujoco.MjData(self.model) for _ in range(threads)],
            self._initial_states(q0), ctrl, persistent_pool=threads > 1)
        return self._arm_run(state, sensors)

    def servo_ctrl(self, q_ref: np.ndarray, qd_ref: np.ndarray, tau_ff: np.ndarray
                   ) -> np.ndarray:
        """The servos' set points ctrl = tau_ff + kp q_ref + kd q'_ref on the actuators.

        Args:
            q_ref: (..., 7) joint reference [rad].
            qd_ref: (..., 7) its velocity [rad/s].
            tau_ff: (..., 7) feed-forward torques [N m].

        Returns:
            (..., nu) the actuators' controls (actuator of joint j gets joint j's set point).
        """
        kp, kd, actuator, in_order = self._servo
        ctrl = tau_ff + kp * q_ref + kd * qd_ref
        if in_order:  # actuator j drives joint j: the set points are the ctrl array
            return ctrl
        out = np.zeros(ctrl.shape[:-1] + (self.model.nu,))
        out[..., actuator] = ctrl
        return out

    @cached_property
    def _servo(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """kp, kd (:attr:`servo_gains`), the actuator of each joint, whether actuator j is j's."""
        kp, kd = self.servo_gains
        actuator = self._actuator_of_joint
        return kp, kd, actuator, self.model.nu == 7 and bool(np.all(actuator == np.arange(7)))

    @property
    def _actuator_of_joint(self) -> np.ndarray:
        """Actuator index driving each joint of :data:`CUP_ARM_JOINTS`."""
        trn = self.model.actuator_trnid[:, 0]
        return np.array([int(np.flatnonzero(trn == self.model.joint(n).id)[0])
                         for n in CUP_ARM_JOINTS])

    def _initial_states(self, q0: np.ndarray) -> np.ndarray:
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        data = mujoco.MjData(self.model)
        out = np.empty((len(q0), mujoco.mj_stateSize(self.model, spec)))
        for k, q in enumerate(q0):
            data.qpos[self._mj_qpos], data.qvel[:] = q, 0.0
            mujoco.mj_getState(self.model, data, out[k], spec)
        return out

    def _arm_run(self, state: np.ndarray, sensors: np.ndarray) -> ArmRun:
        q = state[..., self._layout["q"]]
        return ArmRun(q, *self._readings(state, sensors))

    def _readings(self, state: np.ndarray, sensors: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """q', torque and the cup's specific force, position and axis, as in :class:`ArmRun`.

        Read from ``mujoco.rollout``'s output: q' and the torques are fresh arrays, the cup's
        figures views into ``sensors``.
        """
        at = self._layout
        return (state[..., at["qd"]], sensors[..., at["torque"]], sensors[..., at["cup_accel"]],
                sensors[..., at["cup_pos"]], sensors[..., at["cup_axis"]])

    @cached_property
    def _layout(self) -> dict[str, np.ndarray | slice]:
        """Columns of q, q' and the torques (:data:`CUP_ARM_JOINTS` order) and the cup's sensors.

        q and q' in a FULLPHYSICS state, the torques and the cup's sensors in the sensor data.
        """
        m = self.model
        taus = [m.sensor(f"tau{j + 1}").adr[0] for j in range(7)]  # actuator m1 .. m7
        span = {n: slice(int(m.sensor(n).adr[0]), int(m.sensor(n).adr[0] + m.sensor(n).dim[0]))
                for n in ("cup_accel", "cup_pos", "cup_axis")}
        return {"q": 1 + self._mj_qpos, "qd": 1 + m.nq + self._mj_qpos,
                "torque": np.array(taus)[self._actuator_of_joint], **span}

    @property
    def _pin_frame(self) -> int:
        return self.pin_model.getFrameId("cup", pin.FrameType.OP_FRAME)

    @property
    def _mj_qpos(self) -> np.ndarray:
        return np.array([self.model.joint(n).qposadr[0] for n in CUP_ARM_JOINTS])

    @property
    def lower(self) -> np.ndarray:
        """(7,) lower joint limits [rad]."""
        return self.pin_model.lowerPositionLimit.copy()

    @property
    def upper(self) -> np.ndarray:
        """(7,) upper joint limits [rad]."""
        return self.pin_model.upperPositionLimit.copy()

    def cup_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cup frame by pinocchio: position (3,) [m] and rotation (3, 3), q (7,) [rad]."""
        q = _check_q(q)
        data = self.pin_model.createData()
        pin.framesForwardKinematics(self.pin_model, data, q)
        m = data.oMf[self._pin_frame]
        return m.translation.copy(), m.rotation.copy()

    def cup_pose_mujoco(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cup site by MuJoCo: position (3,) [m] and rotation (3, 3), q (7,) [rad]."""
        q = _check_q(q)
        data = mujoco.MjData(self.model)
        data.qpos[self._mj_qpos] = q
        mujoco.mj_kinematics(self.model, data)
        site = data.site("cup")
        return site.xpos.copy(), site.xmat.reshape(3, 3).copy()

    def cup_positions_mujoco(self, q: np.ndarray) -> np.ndarray:
        """Cup positions (P, 3) [m] by MuJoCo along a joint path q (P, 7) (what a replay shows)."""
        q = np.asarray(q, float)
        if q.ndim != 2 or q.shape[1] != 7:
            raise ShapeMismatch(f"q must be (P, 7), got {q.shape}")
        return np.array([self.cup_pose_mujoco(qk)[0] for qk in q])

    def ik(self, targets: np.ndarray, q_init: np.ndarray | None = None, *,
           iterations: int = 50, damping: float = 1e-4, tol: float = 1e-9,
           posture_gain: float = 0.1,
           stop_beyond: tuple[float, float] | None = None) -> IkResult:
        """Joint path carrying the upright cup through target positions (:func:`cup_ik`).

        Raises:
            ShapeMismatch: targets not (P, 3).
            InvalidParameter: iterations < 1.
        """
        q0 = REST_POSTURE if q_init is None else _check_q(q_init)
        return cup_ik(self.pin_model, self._pin_frame, targets, q0, REST_POSTURE,
                      iterations=iterations, damping=damping, tol=tol,
                      posture_gain=posture_gain, stop_beyond=stop_beyond)


def _check_q(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, float)
    if q.shape != (7,):
        raise ShapeMismatch(f"q must be (7,) joint angles in {CUP_ARM_JOINTS}, got {q.shape}")
    return q
