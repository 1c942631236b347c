"""Play joint references on the simulated G1 (MuJoCo) and measure balance.

The servos receive references sampled at ``rate`` [Hz] (linearly interpolated between samples);
each sample records the CoG and its velocity (:func:`com_acceleration` differentiates it over a
chosen window, for the inverted-pendulum ZMP of Eqs. (55)-(57)), the sole sensor forces and
positions (for the CoP, Eq. (67)), and the measured joints.

The robot has fallen when any geom other than the sole spheres touches the floor, or when the
pelvis drops below the :class:`FallRule`'s height (:func:`core.balance.squat.fall_rule` sets it
from the robot's deepest balanced squat); the rollout stops there.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from core.errors import InvalidParameter, ShapeMismatch
from core.sim.humanoid import Humanoid

__all__ = ["FallRule", "Rollout", "play_references", "com_acceleration"]


@dataclass(frozen=True)
class FallRule:
    """When a rollout has fallen: a body but the soles on the floor, or the pelvis too low.

    Attributes:
        min_pelvis_height: pelvis height [m] below which the robot has fallen (0: contacts
            only).
    """

    min_pelvis_height: float

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_pelvis_height < 2.0:
            raise InvalidParameter(f"min_pelvis_height {self.min_pelvis_height} m must be in "
                                   "[0, 2) m")


@dataclass(frozen=True)
class Rollout:
    """What the simulated robot did, one row per reference sample (until a fall).

    Attributes:
        t: sample times (T,) [s].
        q: measured joints (T, 23) [rad].
        com: CoG (T, 3) [m].
        com_vel: CoG velocity (T, 3) [m / s].
        sole_forces: sensor forces (T, 2, 4) [N].
        sole_points: sensor contact points (T, 2, 4, 3) [m].
        pelvis_height: the pelvis's height (T,) [m].
        fell: whether the robot fell.
        fall_time: time of the fall [s], or None.
        planned: number of samples requested (T == planned unless it fell).
    """

    t: np.ndarray
    q: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    sole_forces: np.ndarray
    sole_points: np.ndarray
    pelvis_height: np.ndarray
    fell: bool
    fall_time: float | None
    planned: int


def _fallen(data: mujoco.MjData, floor: int, soles: set[int], pelvis: int, rule: FallRule
            ) -> bool:
    if data.xpos[pelvis][2] < rule.min_pelvis_height:
        return True
    for c in data.contact[: data.ncon]:
        other = c.geom2 if c.geom1 == floor else c.geom1 if c.geom2 == floor else -1
        if other >= 0 and other not in soles:
            return True
    return False


def play_references(h: Humanoid, qpos0: np.ndarray, q_ref: np.ndarray, rate: float, *,
                    fall: FallRule, qvel0: np.ndarray | None = None) -> Rollout:
    """Send joint references (T, 23) at ``rate`` [Hz] to the servos, starting at qpos0.

    Args:
        h: the G1.
        qpos0: the start (nq,).
        q_ref: joint references (T, 23) [rad].
        rate: their rate [Hz], a whole fraction of the physics rate.
        fall: when the robot has fallen (the rollout stops there).
        qvel0: the start's velocity (nv,) (a push); at rest when None.

    Raises:
        ShapeMismatch: q_ref is not (T, 23).
        InvalidParameter: the rate does not divide into whole physics steps.
    """
    if q_ref.ndim != 2 or q_ref.shape[1] != h.njoints:
        raise ShapeMismatch(f"q_ref has shape {q_ref.shape}; expected (T, {h.njoints})")
    substeps = round(1.0 / (rate * h.model.opt.timestep))
    if substeps < 1 or abs(substeps * rate * h.model.opt.timestep - 1.0) > 1e-6:
        raise InvalidParameter(f"rate {rate} Hz is not a whole fraction of the physics rate "
                               f"{1 / h.model.opt.timestep:.0f} Hz")
    m, data = h.model, mujoco.MjData(h.model)
    data.qpos[:] = qpos0
    if qvel0 is not None:
        data.qvel[:] = qvel0
    data.ctrl[:] = q_ref[0]
    mujoco.mj_forward(m, data)
    floor = m.geom("floor").id
    feet = {m.body(f"{s}_ankle_roll_link").id for s in ("l", "r")}
    soles = {g for g in range(m.ngeom) if m.geom_bodyid[g] in feet and m.geom_type[g] == 2}
    pelvis = m.body("pelvis").id
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("q", "com", "vel", "f", "p", "z")}
    fell, fall_time, previous = False, None, q_ref[0]
    for k, target in enumerate(q_ref):
        for s in range(substeps):
            data.ctrl[:] = previous + (target - previous) * (s + 1) / substeps
            mujoco.mj_step(m, data)
        previous = target
        mujoco.mj_forward(m, data)
        mujoco.mj_subtreeVel(m, data)
        if _fallen(data, floor, soles, pelvis, fall):
            fell, fall_time = True, k / rate
            break
        rows["q"].append(data.qpos[h.qpos_index].copy())
        rows["com"].append(data.subtree_com[h.base_body].copy())
        rows["vel"].append(data.subtree_linvel[h.base_body].copy())
        rows["f"].append(h.sole_forces(data))
        rows["p"].append(h.sole_points(data))
        rows["z"].append(np.array(data.xpos[pelvis][2]))
    n = len(rows["q"])
    stack = {k: np.array(v) if v else np.zeros((0,)) for k, v in rows.items()}
    return Rollout(t=np.arange(n) / rate, q=stack["q"], com=stack["com"], com_vel=stack["vel"],
                   sole_forces=stack["f"], sole_points=stack["p"],
                   pelvis_height=stack["z"].reshape(-1), fell=fell,
                   fall_time=fall_time, planned=len(q_ref))


def com_acceleration(com_vel: np.ndarray, rate: float) -> np.ndarray:
    """CoG acceleration (T, 3) [m / s^2] from its velocity sampled at ``rate`` [Hz].

    Central differences (one-sided at the ends): the mean acceleration around each sample.
    """
    if len(com_vel) < 2:
        raise ShapeMismatch(f"need >= 2 velocity samples; got {len(com_vel)}")
    return np.gradient(com_vel, 1.0 / rate, axis=0)
