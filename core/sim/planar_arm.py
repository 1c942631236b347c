"""The planar arm of the via-point task (thesis Sec. 4.3): n revolute links in the x-y plane.

One link spec makes both models: MuJoCo (an MJCF string, for replaying and showing the arm) and
pinocchio (built joint by joint with the same names, for the tip position and Jacobian). Joints
are mapped by name, never by index. Joint ``j<i>`` turns about +z at the start of link i; with
all angles zero the arm is fully extended along +x, and link i points at phi_i = q_1 + ... + q_i.
The tip site/frame sits at the end of the last link.

Vectorised forward kinematics (:func:`link_points`, :func:`tip_positions`, :func:`tip_jacobians`)
compute the same thing in numpy for many configurations at once, for batched rollouts (tests
compare them with both); :func:`follow_tip_path` is the inverse kinematics of a tip path, sample
after sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from core.errors import InvalidParameter, ShapeMismatch

__all__ = [
    "PlanarArm",
    "planar_arm_mjcf",
    "link_points",
    "tip_positions",
    "tip_jacobians",
    "follow_tip_path",
    "semicircle_configuration",
]


def _check_spec(n_links: int, link_length: float) -> None:
    if not isinstance(n_links, int) or n_links < 1:
        raise InvalidParameter(f"n_links must be an integer >= 1, got {n_links!r}")
    if not np.isfinite(link_length) or link_length <= 0:
        raise InvalidParameter(f"link_length must be > 0 m, got {link_length!r}")


def planar_arm_mjcf(n_links: int = 10, link_length: float = 0.1) -> str:
    """MJCF of the arm: nested bodies ``link<i>`` with hinge ``j<i>`` about z, a ``tip`` site.

    Args:
        n_links: number of links and joints.
        link_length: length of every link [m].

    Returns:
        The MJCF document (gravity off: the task is kinematic).
    """
    _check_spec(n_links, link_length)
    radius = 0.1 * link_length
    body = f'<site name="tip" pos="{link_length} 0 0" size="{radius}"/>'
    for i in reversed(range(1, n_links + 1)):
        pos = "0 0 0" if i == 1 else f"{link_length} 0 0"
        body = (
            f'<body name="link{i}" pos="{pos}"><joint name="j{i}" type="hinge" axis="0 0 1"/>'
            f'<geom type="capsule" fromto="0 0 0 {link_length} 0 0" size="{radius}"'
            f' rgba="0.2 0.5 0.9 1"/>{body}</body>'
        )
    return (
        '<mujoco model="planar_arm"><option gravity="0 0 0" timestep="0.01"/>'
        f'<worldbody><light pos="0 0 3" dir="0 0 -1"/>{body}</worldbody></mujoco>'
    )


def _pinocchio_chain(n_links: int, link_length: float) -> pin.Model:
    """The same chain in pinocchio: revolute-z joints ``j<i>``, a ``tip`` frame."""
    model = pin.Model()
    parent = 0
    for i in range(1, n_links + 1):
        offset = np.zeros(3) if i == 1 else np.array([link_length, 0.0, 0.0])
        placement = pin.SE3(np.eye(3), offset)
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{i}")
        com = np.array([link_length / 2, 0.0, 0.0])
        model.appendBodyToJoint(
            parent, pin.Inertia.FromCylinder(0.1, 0.01, link_length), pin.SE3(np.eye(3), com)
        )
    tip = pin.SE3(np.eye(3), np.array([link_length, 0.0, 0.0]))
    model.addFrame(pin.Frame("tip", parent, tip, pin.FrameType.OP_FRAME))
    return model


def link_points(q: np.ndarray, link_length: float = 0.1) -> np.ndarray:
    """Base, joint and tip positions of the arm for any batch of configurations.

    Args:
        q: (..., n) joint angles [rad].
        link_length: [m].

    Returns:
        (..., n + 1, 2) points [m]: the base (origin), joints 2..n, and the tip.
    """
    phi = np.cumsum(np.asarray(q, dtype=float), axis=-1)
    steps = link_length * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    zero = np.zeros((*steps.shape[:-2], 1, 2))
    return np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)


def tip_positions(q: np.ndarray, link_length: float = 0.1) -> np.ndarray:
    """Tip position x = L sum_i (cos phi_i, sin phi_i), phi_i = q_1 + ... + q_i.

    Args:
        q: (..., n) joint angles [rad].
        link_length: [m].

    Returns:
        (..., 2) tip positions [m].
    """
    phi = np.cumsum(np.asarray(q, dtype=float), axis=-1)
    return link_length * np.stack([np.cos(phi).sum(-1), np.sin(phi).sum(-1)], axis=-1)


def tip_jacobians(q: np.ndarray, link_length: float = 0.1) -> np.ndarray:
    """Tip Jacobians d tip / d q: column i = L sum_{j >= i} (-sin phi_j, cos phi_j).

    Args:
        q: (..., n) joint angles [rad].
        link_length: [m].

    Returns:
        (..., 2, n) Jacobians [m/rad].
    """
    phi = np.cumsum(np.asarray(q, dtype=float), axis=-1)
    tail = np.stack([-np.sin(phi), np.cos(phi)], axis=-2)[..., ::-1]
    return link_length * np.cumsum(tail, axis=-1)[..., ::-1]


def follow_tip_path(x_path: np.ndarray, q_start: np.ndarray, link_length: float = 0.1, *,
                    iterations: int = 20, first_iterations: int = 200,
                    damping: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Joint path whose tip follows x_path: damped least squares, sample after sample.

    Each sample starts from the previous one's solution (the first from ``q_start``) and takes
    Gauss-Newton steps q <- q + J^T (J J^T + damping I)^-1 (x - tip(q)), so the joints move as
    little as the tip's path needs (the arm is redundant); a sample stops once its error is
    below 1e-12 m.

    Args:
        x_path: (N, 2) tip positions [m].
        q_start: (n,) seed of the first sample [rad].
        link_length: [m].
        iterations: steps per sample after the first.
        first_iterations: steps of the first sample.
        damping: [m^2].

    Returns:
        q (N, n) [rad] and the tip's remaining error (N,) [m].

    Raises:
        ShapeMismatch: x_path not (N, 2).
    """
    x_path = np.asarray(x_path, dtype=float)
    if x_path.ndim != 2 or x_path.shape[1] != 2:
        raise ShapeMismatch(f"x_path must be (N, 2), got {x_path.shape}")
    q = np.array(q_start, dtype=float)
    out, err = np.empty((len(x_path), q.size)), np.empty(len(x_path))
    for k, x in enumerate(x_path):
        for _ in range(first_iterations if k == 0 else iterations):
            e, jac = _tip_error_and_jacobian(q, x, link_length)
            if e @ e < 1e-24:
                break
            jjt = jac @ jac.T
            jjt[0, 0] += damping
            jjt[1, 1] += damping
            det = jjt[0, 0] * jjt[1, 1] - jjt[0, 1] * jjt[1, 0]
            q += jac.T @ (np.array([jjt[1, 1] * e[0] - jjt[0, 1] * e[1],
                                    jjt[0, 0] * e[1] - jjt[1, 0] * e[0]]) / det)
        out[k], err[k] = q, np.linalg.norm(x - tip_positions(q, link_length))
    return out, err


def _tip_error_and_jacobian(q: np.ndarray, x: np.ndarray, link_length: float
                            ) -> tuple[np.ndarray, np.ndarray]:
    """The tip error x - tip(q) (2,) and Jacobian (2, n) of one configuration, in one pass."""
    phi = np.cumsum(q)
    c, s = np.cos(phi), np.sin(phi)
    tail_c, tail_s = np.cumsum(c[::-1])[::-1], np.cumsum(s[::-1])[::-1]
    tip = link_length * np.array([tail_c[0], tail_s[0]])
    return x - tip, link_length * np.stack([-tail_s, tail_c])


def semicircle_configuration(n_links: int = 10) -> np.ndarray:
    """Joint angles that bend the arm into a half circle through the base and the tip.

    Every link turns by pi / n relative to the previous one and the first link starts at
    pi / (2 n), so the links are chords of a half circle; the tip ends on the +y axis at the
    circle's diameter, L / sin(pi / (2 n)).

    Returns:
        (n,) joint angles [rad].
    """
    q = np.full(n_links, np.pi / n_links)
    q[0] = np.pi / (2 * n_links)
    return q


@dataclass(frozen=True)
class PlanarArm:
    """The planar arm in MuJoCo and pinocchio, built from one link spec.

    Attributes:
        n_links: number of links (10 in the thesis).
        link_length: length of every link [m] (0.1 in the thesis).
    """

    n_links: int = 10
    link_length: float = 0.1
    mj_model: mujoco.MjModel = field(init=False, repr=False, compare=False)
    pin_model: pin.Model = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _check_spec(self.n_links, self.link_length)
        mj = mujoco.MjModel.from_xml_string(planar_arm_mjcf(self.n_links, self.link_length))
        object.__setattr__(self, "mj_model", mj)
        object.__setattr__(self, "pin_model", _pinocchio_chain(self.n_links, self.link_length))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names ``j1 .. jn``, base to tip: the order of every q in this module."""
        return tuple(f"j{i}" for i in range(1, self.n_links + 1))

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.n_links,):
            raise ShapeMismatch(f"q must have shape ({self.n_links},), got {arr.shape}")
        return arr

    def _pin_q(self, q: np.ndarray) -> np.ndarray:
        """Joint angles in pinocchio's q order, mapped by joint name."""
        out = np.zeros(self.pin_model.nq)
        for name, value in zip(self.joint_names, self._check_q(q), strict=True):
            out[self.pin_model.joints[self.pin_model.getJointId(name)].idx_q] = value
        return out

    def _mj_data(self, q: np.ndarray) -> mujoco.MjData:
        data = mujoco.MjData(self.mj_model)
        for name, value in zip(self.joint_names, self._check_q(q), strict=True):
            data.qpos[self.mj_model.joint(name).qposadr[0]] = value
        mujoco.mj_kinematics(self.mj_model, data)
        return data

    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """Tip position from pinocchio.

        Args:
            q: (n,) joint angles [rad], ordered as :attr:`joint_names`.

        Returns:
            (2,) tip x, y [m].
        """
        data = self.pin_model.createData()
        pin.framesForwardKinematics(self.pin_model, data, self._pin_q(q))
        return data.oMf[self.pin_model.getFrameId("tip")].translation[:2].copy()

    def tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of the tip position from pinocchio (world-aligned, linear rows x and y).

        Args:
            q: (n,) joint angles [rad].

        Returns:
            (2, n) d tip / d q [m/rad], columns ordered as :attr:`joint_names`.
        """
        data = self.pin_model.createData()
        fid = self.pin_model.getFrameId("tip")
        jac = pin.computeFrameJacobian(
            self.pin_model, data, self._pin_q(q), fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        cols = [self.pin_model.joints[self.pin_model.getJointId(n)].idx_v for n in self.joint_names]
        return jac[:2, cols].copy()

    def mujoco_tip_position(self, q: np.ndarray) -> np.ndarray:
        """Tip position of MuJoCo's ``tip`` site (what the user sees).

        Args:
            q: (n,) joint angles [rad].

        Returns:
            (2,) tip x, y [m].
        """
        return self._mj_data(q).site("tip").xpos[:2].copy()

    def replay(self, q_traj: np.ndarray) -> np.ndarray:
        """Replay a joint trajectory in MuJoCo and return the arm's drawn points.

        Args:
            q_traj: (T, n) joint angles [rad].

        Returns:
            (T, n + 1, 2) positions [m] of the base, the joints 2..n and the tip site.
        """
        q_traj = np.asarray(q_traj, dtype=float)
        if q_traj.ndim != 2:
            raise ShapeMismatch(f"q_traj must have shape (T, {self.n_links}), got {q_traj.shape}")
        bodies = [self.mj_model.body(f"link{i}").id for i in range(1, self.n_links + 1)]
        out = np.empty((len(q_traj), self.n_links + 1, 2))
        for t, q in enumerate(q_traj):
            data = self._mj_data(q)
            out[t, :-1] = data.xpos[bodies, :2]
            out[t, -1] = data.site("tip").xpos[:2]
        return out
