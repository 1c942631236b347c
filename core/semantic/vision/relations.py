"""Steps 4-5: per-frame tracks and touches de-noised in time, the relation table, the events.

Presence of each track and each touching relation is median-filtered over ``temporal_window``
frames; tracks present in fewer than ``min_track_frames`` frames are dropped; touches start and
end with hysteresis, and each touching interval's ends move to where its close-pair count
crosses ``edge_level`` x its median (:func:`_refine_edges`). E(t) = 1 when, between frames t-1
and t, a track appears or disappears or a pair starts or stops touching.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import median_filter

from core.semantic.vision.params import VisionParams, VisionResult

__all__ = ["assemble"]


def assemble(seen: list[NDArray[np.int64]], touches: list[dict[tuple[int, int], int]],
             n_tracks: int, params: VisionParams, used_depth: bool) -> VisionResult:
    """De-noise a clip's per-frame observations and derive its relations and events.

    Args:
        seen: per frame, the track ids present.
        touches: per frame, the close-pair count of each touching pair of track ids (a < b).
        n_tracks: the number of tracks (ids 1..n_tracks).
        params: pipeline parameters.
        used_depth: whether touches were found in 3-D.
    """
    t = len(seen)
    presence = np.zeros((t, n_tracks + 1), bool)
    for k, ids in enumerate(seen):
        presence[k, ids] = True
    presence = _temporal(presence, params.temporal_window)
    presence[:, presence.sum(axis=0) < params.min_track_frames] = False
    all_pairs = sorted({p for fr in touches for p, c in fr.items()
                        if c >= 2 * params.min_touch_pixels})
    counts = np.zeros((t, len(all_pairs)), np.int32)
    index = {p: i for i, p in enumerate(all_pairs)}
    for k, fr in enumerate(touches):
        for p, c in fr.items():
            if p in index:
                counts[k, index[p]] = c
    touch = _temporal(_hysteresis(counts, params.min_touch_pixels), params.temporal_window)
    touch = _refine_edges(touch, counts, params.edge_level)
    pairs = np.array(all_pairs, dtype=np.int32).reshape(-1, 2)
    both = presence[:, pairs[:, 0]] & presence[:, pairs[:, 1]]
    touch &= both
    alive = touch.any(axis=0)
    pairs, touch, both = pairs[alive], touch[:, alive], both[:, alive]
    relations = np.where(both, np.where(touch, 1, 2), 9).astype(np.int8)
    kinds = _event_kinds(presence, touch)
    events = (kinds.sum(axis=1) > 0).astype(np.uint8)
    return VisionResult(events, relations, pairs, presence[:, 1:], kinds, used_depth)


def _hysteresis(counts: NDArray[np.int32], k: int) -> NDArray[np.bool_]:
    """Touching starts at >= 2k close pixel pairs and lasts while there are >= k."""
    on = np.zeros(counts.shape, bool)
    state = np.zeros(counts.shape[1], bool)
    for t in range(counts.shape[0]):
        state = np.where(state, counts[t] >= k, counts[t] >= 2 * k)
        on[t] = state
    return on


def _refine_edges(touch: NDArray[np.bool_], counts: NDArray[np.int32],
                  level: float) -> NDArray[np.bool_]:
    """Move each touch interval's ends to where its close-pair count crosses ``level`` x its median.

    Border pixels come within ``touch_distance`` a few frames before the surfaces meet and stay
    so a few frames after they part (the count ramps over the last millimetres), so the
    hysteresis detects touches early and untouches late. Like a rise time measured at half
    amplitude, the ends are put where the count crosses a fixed share of the interval's median
    count; intervals only shrink, and an interval never vanishes.
    """
    if level <= 0 or touch.size == 0:
        return touch
    out = touch.copy()
    t = touch.shape[0]
    for j in range(touch.shape[1]):
        col = touch[:, j].astype(np.int8)
        edges = np.diff(np.concatenate([[0], col, [0]]))
        for s, e in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            above = np.flatnonzero(counts[s:e, j] >= level * np.median(counts[s:e, j]))
            if above.size == 0:
                continue
            s2, e2 = s + above[0], s + above[-1] + 1
            out[s:s2, j] = False
            out[e2:min(e, t), j] = False
    return out


def _temporal(x: NDArray[np.bool_], window: int) -> NDArray[np.bool_]:
    if window == 1 or x.size == 0:
        return x
    return median_filter(x.astype(np.uint8), size=(window, 1), mode="nearest").astype(bool)


def _event_kinds(presence: NDArray[np.bool_], touch: NDArray[np.bool_]) -> NDArray[np.int32]:
    kinds = np.zeros((presence.shape[0], 4), np.int32)
    dp = np.diff(presence.astype(np.int8), axis=0)
    dt = np.diff(touch.astype(np.int8), axis=0)
    kinds[1:, 0] = (dt > 0).sum(axis=1)
    kinds[1:, 1] = (dt < 0).sum(axis=1)
    kinds[1:, 2] = (dp > 0).sum(axis=1)
    kinds[1:, 3] = (dp < 0).sum(axis=1)
    return kinds

