"""Benchmark: the least Delta_d any motion with the robot's feet planted can reach (a floor).

PoWER's target on the planted and squat clips is Delta_d (Eq. (66)) down by 30 % without
raising Delta_ZMP. This measures how far down Delta_d can go at all while both feet stay where
the robot's stance put them. Per sample of the clip, the joints q nearest to q_d are found
under the stance's relative foot pose (6 equations), with the CoG's horizontal distance from
the MSP penalised by mu:

    min_q ||q - q_d||^2 + mu ||c(q) - x_MSP||^2   s.t.  the secondary foot's pose in the
                                                      primary foot's frame = the stance's,

by Gauss-Newton steps in the null space of J_F (the base follows the fixed primary foot). mu = 0
leaves the CoG free: what remains is the stance's own mismatch (the person's legs imply feet
elsewhere). Large mu holds the CoG at the MSP, as the balance controller does. The floor at the
balanced rollout's own mean squared CoG distance from the MSP (interpolated on the mu grid) is
what a planted motion reaches without moving its CoG farther from the MSP than the balanced
transfer does: quasi-statically (the static CoP is the CoG's ground point) and with servos that
track their references exactly, so it is a lower bound for what PoWER can reach under the
target's condition.

Second, what PoWER's policy can do: each row of theta (core.experiments.humanoid.policy,
directions per joint group, then the feed-forward and CoG rows) pushed alone, all its blend
parameters at once, at a few sizes, measured on the G1 in MuJoCo against the balanced DMP
(theta = 0): Delta_d and Delta_ZMP changes, and whether the trial is discarded (fell, or its ZMP
left the support on a sample: reward 0). The clips carry no tracker noise: no seed enters.

Usage: python bench/humanoid_floor.py [--motions punch_stance,jump_crouch]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.balance import BalanceController  # noqa: E402
from core.balance.task_priority import feet_fixed_jacobians  # noqa: E402
from core.config import make_config  # noqa: E402
from core.experiments.humanoid import HumanoidConfig  # noqa: E402
from core.experiments.humanoid.plant import balanced_references, play  # noqa: E402
from core.experiments.humanoid.policy import (  # noqa: E402
    GROUPS,
    KINDS,
    WHOLE,
    balanced_policy,
    directions,
    group_masks,
)
from core.experiments.humanoid.scene import motion_scene  # noqa: E402
from core.experiments.humanoid.sources import demonstrators  # noqa: E402
from core.experiments.humanoid.whole_body import whole_body_rows  # noqa: E402
from core.jsonsafe import jsonable  # noqa: E402
from core.sim.humanoid import FOOT_BODIES, Humanoid  # noqa: E402

MUS = (0.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1e3, 1e4, 1e6)  # [1 / m^2 * rad^2] CoG penalty
ITERATIONS = 25  # Gauss-Newton steps per sample (the foot residual ends below 1e-12)
SIZES = (0.25, 0.5, 1.0)  # theta of a row pushed alone
ROWS = tuple(f"{g.split('|')[0].strip('_')}:{k}" for g in GROUPS for k in KINDS) + WHOLE


class _Planted:
    """The G1's kinematics with the primary (left) foot anchored at the stance's pose."""

    def __init__(self, h: Humanoid, qpos0: np.ndarray) -> None:
        self.h, self.model = h, h.pin_model
        self.data = self.model.createData()
        self.primary = self.model.getFrameId(FOOT_BODIES["l"], pin.BODY)
        self.secondary = self.model.getFrameId(FOOT_BODIES["r"], pin.BODY)
        self.q0 = h.pin_configuration(qpos0)
        pin.framesForwardKinematics(self.model, self.data, self.q0)
        self.anchor = self.data.oMf[self.primary].copy()
        self.goal = self.anchor.actInv(self.data.oMf[self.secondary])

    def anchored(self, q: np.ndarray) -> np.ndarray:
        """q with its base moved so that the primary foot is at the anchor."""
        pin.framesForwardKinematics(self.model, self.data, q)
        fix = self.anchor * self.data.oMf[self.primary].inverse()
        out = q.copy()
        out[:7] = pin.SE3ToXYZQUAT(fix * pin.XYZQUATToSE3(q[:7]))
        return out

    def feet_error(self, q: np.ndarray) -> np.ndarray:
        """The relative foot pose's error (6,): translation [m], rotation (log3) [rad]."""
        pin.framesForwardKinematics(self.model, self.data, q)
        rel = self.data.oMf[self.primary].actInv(self.data.oMf[self.secondary])
        return np.concatenate([rel.translation - self.goal.translation,
                               pin.log3(rel.rotation @ self.goal.rotation.T)])

    def nearest(self, joints: np.ndarray, q_d: np.ndarray, msp: np.ndarray, mu: float
                ) -> tuple[np.ndarray, np.ndarray, float]:
        """Joints (23,) nearest to q_d under the feet, the CoG penalised; CoG (2,), residual."""
        q = self.q0.copy()
        q[self.h.pin_q_index] = joints
        for _ in range(ITERATIONS):
            q = self.anchored(q)
            error = self.feet_error(q)
            jac = feet_fixed_jacobians(self.model, self.data, q, self.h.pin_v_index,
                                       self.primary, self.secondary)
            step0 = -np.linalg.pinv(jac.feet) @ error
            null = np.linalg.svd(jac.feet)[2][6:].T  # (23, 17) the feet's null space
            com = jac.com_position[:2]
            rows = np.vstack([null, np.sqrt(mu) * jac.com[:2] @ null])
            rhs = np.concatenate([q_d - q[self.h.pin_q_index] - step0,
                                  np.sqrt(mu) * (msp - com - jac.com[:2] @ step0)])
            dq = step0 + null @ np.linalg.lstsq(rows, rhs, rcond=None)[0]
            v = np.zeros(self.model.nv)
            v[self.h.pin_v_index], v[:6] = dq, jac.base @ dq
            q = pin.integrate(self.model, q, v)
        q = self.anchored(q)
        com = pin.centerOfMass(self.model, self.data, q)[:2]
        return q[self.h.pin_q_index], com, float(np.linalg.norm(self.feet_error(q)))


def _floor_at(front: list[tuple[float, float, float]], deviation: float) -> float:
    """The floor's Delta_d at a CoG deviation, linear in log(deviation) between grid points."""
    devs = np.array([d for _, _, d in front])
    floors = np.array([f for _, f, _ in front])
    order = np.argsort(devs)
    return float(np.interp(np.log(deviation), np.log(devs[order]), floors[order]))


def _rows(scene, ref: np.ndarray, null: np.ndarray, shift: np.ndarray,
          config: HumanoidConfig) -> dict:
    """Each policy row alone at :data:`SIZES`: Delta_d, Delta_ZMP changes and discards."""
    policy = balanced_policy(scene, ref, config.policy.basis_rate, config.policy.n_blend)
    preroll = ref[: scene.start]
    initial, played = play(scene, policy.references(preroll,
                                                    np.zeros((0, config.policy.n_blend))))
    policy = replace(policy, directions=np.concatenate([
        directions(scene, policy, ref, null),
        whole_body_rows(scene, policy, ref, shift, preroll, played)]))
    out = {}
    for r, name in enumerate(ROWS):
        cells = []
        for size in SIZES:
            theta = np.zeros((len(ROWS), config.policy.n_blend))
            theta[r] = size
            m, _ = play(scene, policy.references(preroll, theta))
            cells.append({"theta": size, "delta_d_change": m.delta_d / initial.delta_d - 1,
                          "delta_zmp_change": m.delta_zmp / initial.delta_zmp - 1,
                          "discarded": bool(m.fell or m.zmp_inside_fraction < 1.0)})
        out[name] = cells
        print(f"{scene.name:13s} {name:22s} " + " | ".join(
            f"{c['theta']:.2f}: d {c['delta_d_change']:+6.1%} zmp {c['delta_zmp_change']:+7.1%}"
            f"{' discarded' if c['discarded'] else ''}" for c in cells))
    return {"initial": {"delta_d": initial.delta_d, "delta_zmp": initial.delta_zmp,
                        "discarded": bool(initial.fell or initial.zmp_inside_fraction < 1.0)},
            "rows": out}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motions", default="punch_stance,jump_crouch")
    args = parser.parse_args()
    h = Humanoid()
    legs = group_masks()[0][:, 0]
    tic = time.perf_counter()
    out: dict = {k: {} for k in ("balanced_delta_d", "balanced_delta_d_command",
                                 "balanced_delta_zmp", "balanced_cog_msp_sq", "legs_share",
                                 "floor_cog_free", "floor_cog_at_msp", "floor_at_balanced_cog",
                                 "floor_at_balanced_cog_fraction", "max_foot_residual",
                                 "front", "target_within_floor", "policy_rows")}
    print("least Delta_d with the feet planted as the stance, CoG distance from the MSP "
          "penalised by mu (quasi-static, exact servos)")
    for motion in [m for m in args.motions.split(",") if m]:
        config = make_config(HumanoidConfig, {"motions": [motion]})
        [demonstrator] = demonstrators(config, np.random.default_rng(0))
        scene = motion_scene(h, demonstrator, config)
        ref, null, shift, _ = balanced_references(scene)
        balanced, played = play(scene, ref)
        samples = np.arange(scene.start, played.planned, scene.up)
        msp = BalanceController(h, scene.qpos0).msp
        cog_sq = float(np.mean(np.sum((played.com[samples, :2] - msp) ** 2, axis=1)))
        err = played.q[samples] - scene.q_d
        planted, front, residual = _Planted(h, scene.qpos0), [], 0.0
        commanded = ref[scene.start::scene.up]
        for mu in MUS:
            near = [planted.nearest(commanded[t], scene.q_d[t], msp, mu)
                    for t in range(len(scene.q_d))]
            joints, coms = np.array([n[0] for n in near]), np.array([n[1] for n in near])
            residual = max(residual, *(n[2] for n in near))
            floor = float(np.mean(np.sum((joints - scene.q_d) ** 2, axis=1)))
            deviation = float(np.mean(np.sum((coms - msp) ** 2, axis=1)))
            front.append((mu, floor, deviation))
            print(f"{motion:13s} mu {mu:9.0f}: floor Delta_d {floor:.4f} "
                  f"({floor / balanced.delta_d:6.1%} of the balanced), CoG-MSP mean square "
                  f"{deviation:.2e} m^2")
        at_balanced = _floor_at(front, cog_sq)
        rows = {"balanced_delta_d": balanced.delta_d,
                "balanced_delta_d_command": balanced.delta_d_command,
                "balanced_delta_zmp": balanced.delta_zmp, "balanced_cog_msp_sq": cog_sq,
                "legs_share": float(np.sum(err[:, legs] ** 2) / np.sum(err ** 2)),
                "floor_cog_free": front[0][1], "floor_cog_at_msp": front[-1][1],
                "floor_at_balanced_cog": at_balanced,
                "floor_at_balanced_cog_fraction": at_balanced / balanced.delta_d,
                "max_foot_residual": residual, "front": front,
                "target_within_floor": bool(0.7 * balanced.delta_d >= at_balanced)}
        rows["policy_rows"] = _rows(scene, ref, null, shift, config)
        for key, value in rows.items():
            out[key][motion] = value
        print(f"{motion:13s} balanced: Delta_d {balanced.delta_d:.4f} executed, "
              f"{balanced.delta_d_command:.4f} commanded; CoG-MSP mean square {cog_sq:.2e} m^2; "
              f"floor there {at_balanced:.4f} = {at_balanced / balanced.delta_d:.1%} of the "
              f"balanced (target 70.0 %)")
    print(json.dumps(jsonable({"bench": "humanoid_floor", "motions": list(out["front"]),
                               "mus": list(MUS), **out,
                               "wall_s": time.perf_counter() - tic}), allow_nan=False))


if __name__ == "__main__":
    main()
