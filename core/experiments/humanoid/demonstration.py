"""The demonstration of one motion: the person's body frames, retargeted, filtered, resampled.

A :class:`Demonstrator` holds the person's body-part frames (:class:`core.balance.SkeletonTracks`)
and their hips and ankles at the data's own rate. q_d (T, 23) [rad] is the retargeted and
low-pass filtered joints, computed at that rate and then read on the experiment's clock
(:data:`~core.experiments.humanoid.config.SAMPLE_RATE`, 30 Hz) by linear interpolation in
time, so that capture at 120 Hz and at 30 Hz of one motion give one robot motion in time
(:func:`demonstrated_joints`). For the servos q_d is interpolated to the control rate and
preceded by a stand and a blend-in from the stance (:func:`with_preroll`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from core.balance import Retargeter, SkeletonTracks, demonstrate, smooth_joints
from core.errors import InvalidData
from core.experiments.humanoid.config import SAMPLE_RATE, TrackerConfig
from core.motion import SkeletonStream, body_frames, is_uniform, resample
from core.sim.humanoid import Humanoid

__all__ = ["STAND", "BLEND", "MIN_DURATION", "Demonstrator", "scripted_demonstrator",
           "stream_demonstrator", "demonstrated_joints", "on_clock", "upsample", "with_preroll"]

STAND, BLEND = 0.5, 1.0  # [s] standing still, then blending into the motion
MIN_DURATION = 0.5  # [s] the shortest motion the experiment imitates
_SHANK = 0.42  # [m] knee to ankle of the scripted demonstrator (core.balance.skeleton)


@dataclass(frozen=True)
class Demonstrator:
    """A person's motion as the experiment reads it, at the data's own rate.

    Attributes:
        name: the motion's name.
        source: where it comes from (a recording, a clip's file and licence, a script).
        tracks: body-part frames (``tracks.fps`` is the data's rate [Hz]).
        hips: (T, 2, 3) left and right hip joints [m], world frame, z up.
        ankles: (T, 2, 3) left and right ankles [m].
    """

    name: str
    source: str
    tracks: SkeletonTracks
    hips: np.ndarray
    ankles: np.ndarray

    @property
    def duration(self) -> float:
        """Length of the motion [s]."""
        return (self.tracks.frames - 1) / self.tracks.fps


def scripted_demonstrator(motion: str, rng: np.random.Generator, tracker: TrackerConfig,
                          fps: float = SAMPLE_RATE, source: str = "") -> Demonstrator:
    """The scripted demonstrator (:mod:`core.balance.skeleton`) seen by a noisy tracker.

    The hips and ankles are those of the tracked frames (hip = the thigh's origin, ankle =
    the shank's end), so they carry the tracker's noise too.
    """
    tracks = demonstrate(motion, rng, tracker.position_noise, tracker.angle_noise, fps)
    rot = Rotation.from_quat(tracks.orientation.reshape(-1, 4), scalar_first=True)
    mats = rot.as_matrix().reshape(tracks.frames, len(tracks.parts), 3, 3)
    hips = np.stack([tracks.position[:, tracks.part(f"{s}_upper_leg")] for s in "lr"], axis=1)
    ankles = np.stack([tracks.position[:, tracks.part(f"{s}_lower_leg")]
                       - _SHANK * mats[:, tracks.part(f"{s}_lower_leg"), :, 2] for s in "lr"],
                      axis=1)
    return Demonstrator(motion, source or f"scripted {motion}", tracks, hips, ankles)


def stream_demonstrator(stream: SkeletonStream, name: str, source: str) -> Demonstrator:
    """A person's skeleton stream (any importer, any rate) as the experiment reads it.

    Uneven times are first resampled at the stream's median rate; body-part frames come from
    :func:`core.motion.body_frames` (the stream's orientations when it has them, else limb
    directions), at the stream's own rate.

    Raises:
        InvalidData: the stream is shorter than :data:`MIN_DURATION`, or its frames cannot be
            built (two joints at one point).
    """
    duration = float(stream.t[-1] - stream.t[0])
    if duration < MIN_DURATION:
        raise InvalidData(f"the motion {name!r} lasts {duration:.2f} s; at least "
                          f"{MIN_DURATION} s is needed")
    even = stream if is_uniform(stream) else resample(stream, stream.rate)
    tracks = body_frames(even, name=name)
    hips = np.stack([even.joint(f"{s}_hip") for s in "lr"], axis=1)
    ankles = np.stack([even.joint(f"{s}_ankle") for s in "lr"], axis=1)
    return Demonstrator(name, source, tracks, hips, ankles)


def on_clock(values: np.ndarray, fps: float, rate: float = SAMPLE_RATE) -> np.ndarray:
    """Samples (T, ...) at ``fps`` [Hz] read at ``rate`` [Hz] by linear interpolation in time.

    The clock starts with the first sample and ends at the last whole tick before the data
    ends: (floor((T - 1) rate / fps) + 1, ...).
    """
    t_in = np.arange(len(values)) / fps
    t_out = np.arange(int(np.floor(t_in[-1] * rate + 1e-9)) + 1) / rate
    flat = values.reshape(len(values), -1)
    out = np.stack([np.interp(t_out, t_in, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape(len(t_out), *values.shape[1:])


def demonstrated_joints(h: Humanoid, demonstrator: Demonstrator, cutoff: float) -> np.ndarray:
    """q_d (T, 23) [rad] on the experiment's clock: retargeted and filtered at the data's rate.

    Raises:
        InvalidData: the motion is shorter than :data:`MIN_DURATION`.
    """
    if demonstrator.duration < MIN_DURATION:
        raise InvalidData(f"the motion {demonstrator.name!r} lasts {demonstrator.duration:.2f} s;"
                          f" at least {MIN_DURATION} s is needed")
    fps = demonstrator.tracks.fps
    q = smooth_joints(Retargeter(h).joints(demonstrator.tracks), fps, cutoff)
    return on_clock(q, fps)


def upsample(q: np.ndarray, up: int) -> np.ndarray:
    """Linear interpolation of q (T, J) to ``up`` times the rate: ((T - 1) up + 1, J)."""
    t_in = np.arange(len(q)) * up
    t_out = np.arange((len(q) - 1) * up + 1)
    return np.stack([np.interp(t_out, t_in, q[:, j]) for j in range(q.shape[1])], axis=1)


def with_preroll(q0: np.ndarray, motion: np.ndarray, rate: float) -> np.ndarray:
    """``STAND`` s at q0 (23,), a ``BLEND`` s raised-cosine blend, then the motion (T_c, 23)."""
    n_stand, n_blend = round(STAND * rate), round(BLEND * rate)
    w = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_blend) / n_blend))
    return np.vstack([np.tile(q0, (n_stand, 1)), q0 + w[:, None] * (motion[0] - q0), motion])
