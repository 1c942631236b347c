"""Steps 4-5: per-frame tracks and touches de-noised in time, objects, relations, events.

1. Presence of each track: gaps of at most ``fill_gap`` frames are filled (a track lost for a
   moment and found again, :mod:`~core.semantic.vision.tracking`, was there all along), then
   the hold rule (:mod:`~core.semantic.vision.hold`); tracks present in fewer than
   ``min_track_frames`` frames are dropped.
2. Touching of each pair of tracks: it starts at >= 2 ``min_touch_pixels`` pixel pairs closer than
   ``touch_distance`` and lasts while >= ``min_touch_pixels`` are closer than ``keep_distance``
   (hysteresis in the count and in the distance: where a hand holds an object, the hand is in
   front of it and their common border is an occlusion edge a finger's thickness deep, while the
   contact itself is hidden), provided the touch is confirmed: >= ``min_touch_pixels`` pairs
   closer than ``touch_distance`` in at least ``keep_evidence`` of its first ``keep_window``
   frames (counted from its start, whether or not the touch lasts through them). An unconfirmed
   touch lasts only while >= ``min_touch_pixels`` pairs are closer than ``touch_distance``: a
   one-frame dip onto an object is not held by the hand hovering near it, while a grasp whose
   close pairs flicker in its first frames is. In the filled gaps of either track the last seen
   state is kept; each touching interval's ends move to where its
   count crosses ``edge_level`` x its median, by at most ``edge_shift`` frames
   (:func:`_refine_edges`); then the hold rule.
3. Objects (``group``): two tracks are one object, joined transitively, when they touch in at
   least ``group_touch`` of the frames they are both present (and at least
   ``min_track_frames`` of them) and either look alike (mean colours within ``group_colour``,
   Lab with the lightness weighted as in the segmentation: the palm and the fingers, the inner
   and outer wall of a bowl) or move together (in the frames where either moves faster than
   ``motion_speed``, at least ``motion_frames`` of them, their velocities differ by at most
   ``motion_agreement`` of the faster one's, in the median: a hand and its sleeve); and when
   the tracker saw one merge into the other and they look alike. An object is present when
   any of its tracks is, and touches another when any of their tracks do (then the hold rule
   once more).
4. Events (2.1.1): E(t) = 1 when, between frames t-1 and t, an object appears or disappears or a
   pair of objects starts or stops touching; E(0) = 0. The relation table (T, P) uses the SEC
   codes 1 touching, 2 not touching, 9 either object absent, for every pair of objects that
   touched in at least one frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.semantic.vision.hold import fill_gaps, hold_filter, runs
from core.semantic.vision.params import EventParams, VisionResult

__all__ = ["assemble", "Observations"]


class Observations:
    """What the per-frame stages saw in a clip, for :func:`assemble`.

    Attributes:
        seen: per frame, the track ids present.
        touches: per frame, the close-pair count of each pair of track ids (a < b).
        keeps: per frame, the same within the keep distance (``TouchingParams``).
        n_tracks: the number of tracks (ids 1..n_tracks).
        colours: (n_tracks + 1, 3) each track's mean Lab colour.
        positions: (T, n_tracks + 1, 2) [px] each track's centroid, NaN where unseen.
        merges: pairs of tracks the tracker saw merge.
        lightness_weight: weight of the lightness difference in colour distances.
        used_depth: whether touches were found in 3-D.
    """

    def __init__(self, seen: list[NDArray[np.int64]], touches: list[dict[tuple[int, int], int]],
                 keeps: list[dict[tuple[int, int], int]], n_tracks: int,
                 colours: NDArray[np.float64], positions: NDArray[np.float64],
                 merges: set[tuple[int, int]], lightness_weight: float,
                 used_depth: bool) -> None:
        self.seen, self.touches, self.keeps, self.n_tracks = seen, touches, keeps, n_tracks
        self.colours, self.positions, self.merges = colours, positions, merges
        self.lightness_weight, self.used_depth = lightness_weight, used_depth


def assemble(obs: Observations, params: EventParams,
             min_touch_pixels: int) -> tuple[VisionResult, NDArray[np.int64]]:
    """De-noise a clip's observations; its objects, relations and events (module docstring).

    Returns:
        The result, and the object id of every track (n_tracks + 1,) (0 -> 0; a dropped
        track -> 0).
    """
    raw = _raw_presence(obs)
    presence = hold_filter(fill_gaps(raw, params.fill_gap), params.hold)
    presence[:, presence.sum(axis=0) < params.min_track_frames] = False
    presence[:, 0] = False
    pairs, counts, kept = _pair_counts(obs, presence, min_touch_pixels)
    touch = _hysteresis(counts, kept, min_touch_pixels, params.keep_evidence,
                        params.keep_window)
    unseen = ~raw[:, pairs[:, 0]] | ~raw[:, pairs[:, 1]]
    touch = _carry(touch, unseen)
    touch = hold_filter(_refine_edges(touch, counts, params.edge_level, params.edge_shift),
                        params.hold)
    touch &= presence[:, pairs[:, 0]] & presence[:, pairs[:, 1]]
    roots = _objects(presence, pairs, touch, obs, params) if params.group else \
        np.arange(obs.n_tracks + 1)
    roots[~presence.any(axis=0)] = 0
    obj_presence, obj_pairs, obj_touch = _join(presence, pairs, touch, roots, params.hold)
    return _result(obj_presence, obj_pairs, obj_touch, obs.used_depth), roots


def _raw_presence(obs: Observations) -> NDArray[np.bool_]:
    presence = np.zeros((len(obs.seen), obs.n_tracks + 1), bool)
    for k, ids in enumerate(obs.seen):
        presence[k, ids] = True
    return presence


def _pair_counts(obs: Observations, presence: NDArray[np.bool_], k: int
                 ) -> tuple[NDArray[np.int64], NDArray[np.int32], NDArray[np.int32]]:
    """The pairs of kept tracks that ever reach 2k close pixel pairs, and their counts.

    Returns:
        pairs (P, 2); counts (T, P) within the touch distance and within the keep distance.
    """
    alive: NDArray[np.bool_] = np.asarray(presence.any(axis=0))
    pairs = sorted({p for fr in obs.touches for p, c in fr.items()
                    if c >= 2 * k and alive[p[0]] and alive[p[1]]})
    index = {p: i for i, p in enumerate(pairs)}
    tables = []
    for frames in (obs.touches, obs.keeps):
        counts = np.zeros((len(obs.seen), len(pairs)), np.int32)
        for t, fr in enumerate(frames):
            for p, c in fr.items():
                if p in index:
                    counts[t, index[p]] = c
        tables.append(counts)
    return np.array(pairs, dtype=np.int64).reshape(-1, 2), tables[0], tables[1]


def _hysteresis(counts: NDArray[np.int32], kept: NDArray[np.int32], k: int,
                evidence: int, window: int) -> NDArray[np.bool_]:
    """Hysteresis in count and distance, with the confirmation (module docstring, item 2).

    Args:
        counts: (T, P) close pairs within the touch distance.
        kept: (T, P) close pairs within the keep distance.
        k: ``min_touch_pixels``; a touch starts at >= 2k.
        evidence: frames with >= k close pairs among a touch's first ``window`` that confirm it.
        window: [frames].

    Returns:
        (T, P) touching.
    """
    close = counts >= k
    ahead = np.cumsum(np.vstack([np.zeros((1, counts.shape[1]), np.int64), close]), axis=0)
    confirmed_at = (ahead[np.minimum(np.arange(counts.shape[0]) + window, counts.shape[0])]
                    - ahead[:-1]) >= evidence
    on = np.zeros(counts.shape, bool)
    state = np.zeros(counts.shape[1], bool)
    confirmed = np.zeros(counts.shape[1], bool)
    for t in range(counts.shape[0]):
        start = ~state & (counts[t] >= 2 * k)
        confirmed = np.where(start, confirmed_at[t], confirmed)
        lasts = np.where(confirmed, kept[t] >= k, close[t])
        state = np.where(state, lasts, start)
        on[t] = state
    return on


def _carry(touch: NDArray[np.bool_], unseen: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """In frames where a pair's track is unseen, the pair keeps its last seen state."""
    out = touch.copy()
    for t in range(1, out.shape[0]):
        out[t] = np.where(unseen[t], out[t - 1], out[t])
    return out


def _refine_edges(touch: NDArray[np.bool_], counts: NDArray[np.int32],
                  level: float, shift: int) -> NDArray[np.bool_]:
    """Move each touch interval's ends to where its close-pair count crosses ``level`` x its median.

    Border pixels come within ``touch_distance`` a few frames before the surfaces meet and stay
    so a few frames after they part (the count ramps over the last millimetres), so the
    hysteresis detects touches early and untouches late. Like a rise time measured at half
    amplitude, the ends are put where the count crosses a fixed share of the interval's median
    count, but no more than ``shift`` frames from where they were (the ramp lasts a few frames;
    a held object's median count, from the frames it is carried, says nothing about its first
    contact); intervals only shrink, and an interval never vanishes.
    """
    if level <= 0 or touch.size == 0:
        return touch
    out = touch.copy()
    for j in range(touch.shape[1]):
        start, stop = runs(touch[:, j])
        for s, e in zip(start, stop, strict=True):
            if not touch[s, j]:
                continue
            above = np.flatnonzero(counts[s:e, j] >= level * np.median(counts[s:e, j]))
            if above.size == 0:
                continue
            out[s:s + min(int(above[0]), shift), j] = False
            out[max(s + int(above[-1]) + 1, e - shift):e, j] = False
    return out


def _colour_distance(a: NDArray[np.float64], b: NDArray[np.float64], w: float) -> float:
    d = a - b
    return float(np.sqrt((w * d[0]) ** 2 + d[1] ** 2 + d[2] ** 2))


def _objects(presence: NDArray[np.bool_], pairs: NDArray[np.int64], touch: NDArray[np.bool_],
             obs: Observations, params: EventParams) -> NDArray[np.int64]:
    """The object (its lowest track id) of every track (module docstring, item 3)."""
    parent = np.arange(obs.n_tracks + 1)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = int(parent[i])
        return i

    def alike(a: int, b: int) -> bool:
        return _colour_distance(obs.colours[a], obs.colours[b],
                                obs.lightness_weight) <= params.group_colour

    velocity = np.diff(obs.positions, axis=0, prepend=np.nan)
    joined = [(int(a), int(b)) for a, b in obs.merges
              if presence[:, a].any() and presence[:, b].any() and alike(a, b)]
    for j, (a, b) in enumerate(pairs):
        both = presence[:, a] & presence[:, b]
        if both.sum() < params.min_track_frames or touch[both, j].mean() < params.group_touch:
            continue
        if alike(a, b) or _move_together(velocity[:, a], velocity[:, b], params):
            joined.append((int(a), int(b)))
    for a, b in joined:
        ra, rb = find(a), find(b)
        parent[max(ra, rb)] = min(ra, rb)
    return np.array([find(i) for i in range(obs.n_tracks + 1)], dtype=np.int64)


def _move_together(va: NDArray[np.float64], vb: NDArray[np.float64],
                   params: EventParams) -> bool:
    """Whether two tracks' velocities (T, 2) [px/frame] agree while they move (item 3)."""
    sa, sb = np.linalg.norm(va, axis=1), np.linalg.norm(vb, axis=1)
    fast = np.fmax(sa, sb)
    moving = np.isfinite(sa) & np.isfinite(sb) & (fast >= params.motion_speed)
    if moving.sum() < params.motion_frames:
        return False
    gap = np.linalg.norm(va[moving] - vb[moving], axis=1) / fast[moving]
    return bool(np.median(gap) <= params.motion_agreement)


def _join(presence: NDArray[np.bool_], pairs: NDArray[np.int64], touch: NDArray[np.bool_],
          roots: NDArray[np.int64], hold: int) -> tuple[NDArray, NDArray, NDArray]:
    """Presence (T, N + 1) and touching (T, P') of objects from those of their tracks."""
    obj = np.zeros_like(presence)
    for i in np.flatnonzero(roots):
        obj[:, roots[i]] |= presence[:, i]
    ra, rb = roots[pairs[:, 0]], roots[pairs[:, 1]]
    keys = sorted({(int(min(a, b)), int(max(a, b))) for a, b in zip(ra, rb, strict=True)
                   if a != b and a > 0 and b > 0})
    index = {p: i for i, p in enumerate(keys)}
    joined = np.zeros((presence.shape[0], len(keys)), bool)
    for j, (a, b) in enumerate(zip(ra, rb, strict=True)):
        key = (int(min(a, b)), int(max(a, b)))
        if key in index:
            joined[:, index[key]] |= touch[:, j]
    obj_pairs = np.array(keys, dtype=np.int64).reshape(-1, 2)
    joined = hold_filter(joined, hold) & obj[:, obj_pairs[:, 0]] & obj[:, obj_pairs[:, 1]]
    alive = joined.any(axis=0)
    return obj, obj_pairs[alive], joined[:, alive]


def _result(presence: NDArray[np.bool_], pairs: NDArray[np.int64], touch: NDArray[np.bool_],
            used_depth: bool) -> VisionResult:
    both = presence[:, pairs[:, 0]] & presence[:, pairs[:, 1]]
    relations = np.where(both, np.where(touch, 1, 2), 9).astype(np.int8)
    kinds = _event_kinds(presence, touch)
    events = (kinds.sum(axis=1) > 0).astype(np.uint8)
    return VisionResult(events, relations, pairs.astype(np.int32), presence[:, 1:], kinds,
                        used_depth)


def _event_kinds(presence: NDArray[np.bool_], touch: NDArray[np.bool_]) -> NDArray[np.int32]:
    kinds = np.zeros((presence.shape[0], 4), np.int32)
    dp = np.diff(presence.astype(np.int8), axis=0)
    dt = np.diff(touch.astype(np.int8), axis=0)
    kinds[1:, 0] = (dt > 0).sum(axis=1)
    kinds[1:, 1] = (dt < 0).sum(axis=1)
    kinds[1:, 2] = (dp > 0).sum(axis=1)
    kinds[1:, 3] = (dp < 0).sum(axis=1)
    return kinds
