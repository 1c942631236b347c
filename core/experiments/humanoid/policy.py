"""The learned policy: a DMP whose shape parameters are time-varying blends of directions.

The balanced q_r is encoded as a DMP (23 DOF, :func:`basis_count` functions; the weights are the
least-squares fit of the DMP's exact rollout, which is linear in them, to q_r). PoWER's
parameters theta (R, M) are the DMP's shape parameters restricted to R fixed directions in
weight space, each modulated in time by M = ``n_blend`` coarse parameters.

Per joint group (legs, waist, right arm, left arm), three directions (:data:`KINDS`): towards
the demonstration's own DMP fit; towards q_r + (I - J_a^+ J_a)(q_d - q_r), the part of the
fidelity gap in the balance task's null space (it moves neither the CoG nor the feet to first
order); scaling the motion's amplitude. Then two whole-body rows (:data:`WHOLE`,
:mod:`core.experiments.humanoid.whole_body`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from core.errors import ExperimentError
from core.experiments.humanoid.config import ExplorationConfig
from core.experiments.humanoid.demonstration import upsample
from core.experiments.humanoid.scene import MotionScene
from core.sim.humanoid import G1_JOINTS
from core.trajectory import DMP

__all__ = ["RIDGE", "GROUPS", "KINDS", "WHOLE", "Policy", "balanced_policy", "directions",
           "group_masks", "exploration_std", "legs_share", "basis_count"]

RIDGE = 1e-7  # relative ridge of the position least-squares fit of the DMP weights
GROUPS = ("_leg_", "torso", "r_shoulder|r_elbow", "l_shoulder|l_elbow")
"""Joint groups of the policy: legs, waist, right arm, left arm (name patterns)."""
KINDS = ("towards", "null", "amplitude")
"""Per-group policy directions, in the order of theta's rows (then ``WHOLE``)."""
WHOLE = ("feedforward", "cog")
"""Whole-body rows after the per-group ones: balanced feed-forward, CoG preview shift."""


def _group_of(name: str) -> int:
    for g, pattern in enumerate(GROUPS):
        if any(p in name for p in pattern.split("|")):
            return g
    raise ExperimentError(f"joint {name!r} is in no policy group")


def group_masks() -> list[np.ndarray]:
    """Per group of :data:`GROUPS`, a (23, 1) mask of its joints."""
    groups = np.array([_group_of(name) for name in G1_JOINTS])
    return [(groups == g)[:, None] for g in range(len(GROUPS))]


def _bumps(t: np.ndarray, n: int, duration: float) -> np.ndarray:
    """Normalised Gaussian bumps (T, n) evenly spread over [0, duration] (width = spacing)."""
    centers = np.linspace(0.0, duration, n)
    width = duration / max(n - 1, 1)
    act = np.exp(-0.5 * ((t[:, None] - centers[None, :]) / width) ** 2)
    return act / act.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class Policy:
    """DMP shape parameters as time-varying blends of fixed directions in weight space.

    w(theta) = w_b + sum_r D_r * (B theta_r)  (B theta_r (N,) scales basis function n's column),
    with w_b (23, N) the balanced DMP and D_r (23, N) the directions (see :func:`directions`);
    theta (R, M). ``blend`` B (N, M) spreads the M coarse parameters over the DMP's N basis
    functions by their peak times; ``psi`` (T, M) is B at the tracker samples.
    """

    dmp: DMP
    balanced_weights: np.ndarray  # (23, N)
    position_matrix: np.ndarray  # (T_c, N)
    position_offset: np.ndarray  # (T_c, 23)
    gram: np.ndarray  # (N, N), ridge-regularised M^T M
    psi: np.ndarray  # (T, M)
    blend: np.ndarray  # (N, M)
    directions: np.ndarray  # (R, 23, N)

    def fit(self, y: np.ndarray) -> np.ndarray:
        """Weights (23, N) whose rollout fits y (T_c, 23) best (ridge least squares)."""
        return self.fit_change(y - self.position_offset)

    def fit_change(self, dy: np.ndarray) -> np.ndarray:
        """Weight change (23, N) whose rollout change fits dy (T_c, 23) best (linear)."""
        return np.linalg.solve(self.gram, self.position_matrix.T @ dy).T

    def weights(self, theta: np.ndarray) -> np.ndarray:
        """w(theta) (23, N) for theta (R, M)."""
        return self.balanced_weights + np.einsum("rjn,rn->jn", self.directions,
                                                 theta @ self.blend.T)

    def references(self, preroll: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The servo references (T_c, 23) [rad]: ``preroll`` then the DMP rollout of theta."""
        motion = self.position_offset + self.position_matrix @ self.weights(theta).T
        return np.vstack([preroll, motion])


def basis_count(samples: int, rate: float, basis_rate: float) -> int:
    """DMP basis functions for ``samples`` control samples at ``rate`` [Hz].

    ``basis_rate`` per second, at least 2, at most one per two samples (a least-squares fit
    needs more samples than weights).
    """
    return int(np.clip(round(basis_rate * (samples - 1) / rate), 2, samples // 2))


def balanced_policy(scene: MotionScene, balanced: np.ndarray, basis_rate: float, n_blend: int
                    ) -> Policy:
    """The balanced DMP (fitted to q_r ``balanced`` (T_c, 23)) and its linear rollout map.

    No directions yet (R = 0).

    Raises:
        ExperimentError: the DMP's time grid does not match the motion's samples.
    """
    motion = balanced[scene.start:]
    t = np.arange(len(motion)) / scene.rate
    n_basis = basis_count(len(motion), scene.rate, basis_rate)
    dmp = DMP.fit(t, motion, n_basis)
    lin = dmp.linear_map(1.0 / scene.rate, t[-1])
    if lin.position_matrix.shape[0] != len(motion):
        raise ExperimentError(f"DMP grid has {lin.position_matrix.shape[0]} samples, the motion "
                              f"{len(motion)}")
    m = lin.position_matrix
    gram = m.T @ m
    gram += RIDGE * np.trace(gram) / len(gram) * np.eye(len(gram))
    peaks = t[np.argmax(dmp.activations(t), axis=0)]
    policy = Policy(dmp, np.zeros((len(G1_JOINTS), n_basis)), m, lin.position_offset, gram,
                    _bumps(t[:: scene.up], n_blend, t[-1]), _bumps(peaks, n_blend, t[-1]),
                    np.zeros((0, len(G1_JOINTS), n_basis)))
    return replace(policy, balanced_weights=policy.fit(motion))


def directions(scene: MotionScene, policy: Policy, balanced: np.ndarray, null: np.ndarray
               ) -> np.ndarray:
    """The per-group directions (3 G, 23, N), rows in :data:`KINDS` order per group.

    Per joint group: towards the demonstration's own DMP fit; towards the null-space target
    q_r + (I - J_a^+ J_a)(q_d - q_r) (fidelity that moves neither the CoG nor the feet, to first
    order); the motion's amplitude (w_b minus a still posture at its mean).
    """
    motion = balanced[scene.start:]
    masks = group_masks()
    w_b = policy.balanced_weights
    whole = {"towards": policy.fit(upsample(scene.q_d, scene.up)) - w_b,
             "null": policy.fit(null[scene.start:]) - w_b,
             "amplitude": w_b - policy.fit(np.broadcast_to(motion.mean(axis=0), motion.shape))}
    return np.array([whole[kind] * mask for mask in masks for kind in KINDS])


def legs_share(q_exec: np.ndarray, q_d: np.ndarray) -> float:
    """The legs' share of Delta_d (Eq. (66)) of executed joints (T, 23) against q_d (T, 23)."""
    d2 = np.sum((q_exec - q_d[: len(q_exec)]) ** 2, axis=0)
    total = float(d2.sum())
    return float(d2[group_masks()[0][:, 0]].sum() / total) if total > 0 else 0.0


def exploration_std(cfg: ExplorationConfig, legs_dominate: bool) -> np.ndarray:
    """Standard deviation (3 G + 2,) of each theta row: per group ``KINDS``, then ``WHOLE``.

    The legs' "towards" row explores by ``cfg.legs_dominant`` when the legs' error dominates
    (``legs_dominate``), else by ``cfg.legs``; the other groups' by ``cfg.towards``.
    """
    legs = cfg.legs_dominant if legs_dominate else cfg.legs
    per_group = [{"towards": legs if g == 0 else cfg.towards,
                  "null": cfg.null, "amplitude": cfg.amplitude}
                 for g in range(len(GROUPS))]
    factors = [p[kind] for p in per_group for kind in KINDS]
    factors += [cfg.feedforward, cfg.cog]
    return cfg.std * np.array(factors)
