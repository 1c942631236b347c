"""Step 2: segment identities carried from frame to frame.

Each frame, in three passes:

1. **Overlap with the predicted region.** Every track's pixels of the previous frame are moved
   by its velocity (constant-velocity prediction, ``predict``); a segment inherits the track
   whose predicted region it overlaps most (overlap >= ``overlap`` of the smaller of the two,
   mean colour within ``colour_tolerance``, and on the overlap a mean depth change of at most
   ``overlap_depth``: an object that enters in front of the background is not a piece of it),
   largest segments first. With ``split``, a segment
   whose best track is already taken still inherits it when at least ``split_cover`` of the
   segment lies in that track's region: the pieces of an object cut by an occluder, or of an
   over-segmented one, keep one identity.
2. **Re-identification.** A segment left over is matched (Hungarian assignment) to a track not
   seen in this frame and lost for at most ``reid_frames``: its centroid within ``reid_gate``
   widths (square root of the area) of the track's predicted centroid, similar colour, area
   within a factor ``reid_area_ratio``, mean depth within ``reid_depth``. This carries a track
   through a jump the overlap cannot bridge (an object faster than its own width per frame)
   and through a short occlusion.
3. Every segment still left over starts a new track.

When a segment inherits one track and also covers at least ``split_cover`` of another track's
predicted region that no segment took (similar colour, consistent depth), the other track has
merged into it: the pair is kept in :attr:`SegmentTracker.merges` (two pieces of one object
that have grown together; :mod:`~core.semantic.vision.relations` joins them).

A track's velocity [px/frame] is the smoothed displacement of its centroid between the frames
it was seen in; its colour the running mean of its segments' mean Lab colour.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from core.semantic.vision.params import TrackingParams

__all__ = ["SegmentTracker", "SegmentStats", "segment_stats"]

_BIG = 1e9


class SegmentStats:
    """Per-label statistics of one frame's segments (index 0: unassigned pixels).

    Attributes:
        area: (n,) pixels.
        centroid: (n, 2) [px] x, y.
        colour: (n, 3) mean CIE Lab.
        depth: (n,) mean smoothed depth [m], 0 without depth.
    """

    def __init__(self, area: NDArray, centroid: NDArray, colour: NDArray, depth: NDArray):
        self.area, self.centroid, self.colour, self.depth = area, centroid, colour, depth


def segment_stats(labels: NDArray[np.int32], rgb: NDArray[np.uint8],
                  depth: NDArray[np.float32] | None) -> SegmentStats:
    """Area, centroid, mean Lab colour and mean depth of every label of a frame."""
    n = int(labels.max()) + 1
    flat = labels.ravel()
    area = np.bincount(flat, minlength=n).astype(np.float64)
    safe = np.maximum(area, 1.0)
    h, w = labels.shape
    xs = np.bincount(flat, np.tile(np.arange(w, dtype=np.float64), h), minlength=n)
    ys = np.bincount(flat, np.repeat(np.arange(h, dtype=np.float64), w), minlength=n)
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float64)
    colour = np.stack([np.bincount(flat, lab[:, k], minlength=n) for k in range(3)], axis=1)
    if depth is None:
        mean_z = np.zeros(n)
    else:
        zf = depth.ravel().astype(np.float64)
        valid = np.bincount(flat, zf > 0, minlength=n)
        mean_z = np.bincount(flat, zf, minlength=n) / np.maximum(valid, 1.0)
    return SegmentStats(area, np.stack([xs, ys], axis=1) / safe[:, None],
                        colour / safe[:, None], mean_z)


class SegmentTracker:
    """Carries segment identities from frame to frame (module docstring).

    Args:
        params: the tracking parameters.

    Attributes:
        n_tracks: tracks made so far (ids 1..n_tracks).
        merges: pairs (absorbed track, track it merged into) seen so far.
    """

    def __init__(self, params: TrackingParams = TrackingParams()) -> None:
        self.params = params
        self.n_tracks = 0
        self.merges: set[tuple[int, int]] = set()
        self._frame = -1
        self._map: NDArray[np.int64] | None = None  # previous frame's track of every pixel
        self._zmap: NDArray[np.float32] | None = None  # and its depth
        cap = 64
        self._seen = np.full(cap, -1, np.int64)  # last frame seen
        self._centroid = np.zeros((cap, 2))
        self._velocity = np.zeros((cap, 2))
        self._area = np.zeros(cap)
        self._colour = np.zeros((cap, 3))
        self._depth = np.zeros(cap)
        self._colour_sum = np.zeros((cap, 3))
        self._count = np.zeros(cap)

    def colours(self) -> NDArray[np.float64]:
        """Mean Lab colour (n_tracks + 1, 3) of every track over the frames it was seen."""
        n = self.n_tracks + 1
        return self._colour_sum[:n] / np.maximum(self._count[:n], 1.0)[:, None]

    def positions(self, ids: NDArray[np.int64]) -> NDArray[np.float64]:
        """Centroids (k, 2) [px] of tracks ``ids`` where they were last seen."""
        return self._centroid[ids].copy()

    def update(self, labels: NDArray[np.int32], rgb: NDArray[np.uint8],
               depth: NDArray[np.float32] | None = None) -> NDArray[np.int64]:
        """Track id (>= 1) of each label of this frame; index 0 (unassigned) -> 0.

        Args:
            labels: (H, W) segment labels of this frame.
            rgb: (H, W, 3) uint8 the frame.
            depth: (H, W) smoothed depth [m], or None.
        """
        self._frame += 1
        st = segment_stats(labels, rgb, depth)
        n = st.area.shape[0]
        tracks = np.zeros(n, np.int64)
        if self._map is not None:
            self._by_overlap(labels, st, depth, tracks)
            if self.params.reid_frames > 0:
                self._reidentify(st, tracks)
        for c in np.flatnonzero(tracks[1:] == 0) + 1:
            tracks[c] = self._new()
        self._record(labels, st, tracks)
        self._zmap = depth
        return tracks

    # -- pass 1
    def _predicted_map(self) -> tuple[NDArray[np.int64], NDArray[np.float32] | None]:
        """The previous frame's track map and depth, each moving track shifted by its velocity."""
        prev, zprev = self._map, self._zmap
        assert prev is not None
        if not self.params.predict:
            return prev, zprev
        step = np.round(self._velocity[: self.n_tracks + 1]).astype(np.int64)
        moving = np.flatnonzero(np.any(step != 0, axis=1))
        if moving.size == 0:
            return prev, zprev
        ys, xs = np.nonzero(np.isin(prev, moving))
        tid = prev[ys, xs]
        out = prev.copy()
        out[ys, xs] = 0
        h, w = prev.shape
        ny, nx = ys + step[tid, 1], xs + step[tid, 0]
        ok = (ny >= 0) & (ny < h) & (nx >= 0) & (nx < w)
        out[ny[ok], nx[ok]] = tid[ok]
        if zprev is None:
            return out, None
        zout = zprev.copy()
        zout[ny[ok], nx[ok]] = zprev[ys[ok], xs[ok]]
        return out, zout

    def _by_overlap(self, labels: NDArray[np.int32], st: SegmentStats,
                    depth: NDArray[np.float32] | None, tracks: NDArray[np.int64]) -> None:
        pred, zpred = self._predicted_map()
        n, m = st.area.shape[0], self.n_tracks + 1
        code = pred.ravel() * n + labels.ravel()
        joint = np.bincount(code, minlength=m * n).reshape(m, n)
        joint[0, :] = 0
        joint[:, 0] = 0
        dz = self._depth_change(code, m * n, zpred, depth).reshape(m, n)
        region = joint.sum(axis=1)  # each track's predicted region inside the image
        p = self.params
        taken: set[int] = set()
        for c in np.argsort(-st.area[1:], kind="stable") + 1:
            for t in np.argsort(-joint[:, c], kind="stable")[:3]:
                ov = joint[t, c]
                if ov == 0:
                    break
                if ov < p.overlap * min(st.area[c], region[t]) or dz[t, c] > p.overlap_depth:
                    continue
                if np.linalg.norm(st.colour[c] - self._colour[t]) > p.colour_tolerance:
                    continue
                if int(t) in taken and not (p.split and ov >= p.split_cover * st.area[c]):
                    continue
                tracks[c] = t
                taken.add(int(t))
                break
        self._merged(joint, region, dz, st, tracks)

    def _merged(self, joint: NDArray[np.int64], region: NDArray[np.int64],
                dz: NDArray[np.float64], st: SegmentStats, tracks: NDArray[np.int64]) -> None:
        """Record tracks no segment took whose region lies mostly in one segment (a merge)."""
        p = self.params
        lost = np.setdiff1d(np.flatnonzero(region > 0), tracks)
        for t in lost:
            c = int(np.argmax(joint[t]))
            if tracks[c] == 0 or joint[t, c] < p.split_cover * region[t]:
                continue
            if dz[t, c] > p.overlap_depth:
                continue
            if np.linalg.norm(st.colour[c] - self._colour[t]) <= p.colour_tolerance:
                self.merges.add((int(t), int(tracks[c])))

    @staticmethod
    def _depth_change(code: NDArray[np.int64], size: int, zpred: NDArray[np.float32] | None,
                      depth: NDArray[np.float32] | None) -> NDArray[np.float64]:
        """Mean |depth now - predicted depth| [m] over each (track, segment) overlap; 0 unknown."""
        if zpred is None or depth is None:
            return np.zeros(size)
        a, b = depth.ravel(), zpred.ravel()
        valid = (a > 0) & (b > 0)
        total = np.bincount(code, np.where(valid, np.abs(a - b), 0.0), minlength=size)
        return total / np.maximum(np.bincount(code, valid, minlength=size), 1.0)

    # -- pass 2
    def _reidentify(self, st: SegmentStats, tracks: NDArray[np.int64]) -> None:
        p = self.params
        free = np.flatnonzero(tracks[1:] == 0) + 1
        used = set(tracks[tracks > 0].tolist())
        ids = np.arange(1, self.n_tracks + 1)
        lost = ids[(self._seen[ids] >= self._frame - p.reid_frames)
                   & ~np.isin(ids, list(used))]
        if free.size == 0 or lost.size == 0:
            return
        gap = (self._frame - self._seen[lost])[:, None]
        guess = self._centroid[lost] + self._velocity[lost] * gap
        width = np.sqrt(np.maximum(self._area[lost][:, None], st.area[free][None]))
        dist = np.linalg.norm(st.centroid[free][None] - guess[:, None], axis=2) / width
        colour = np.linalg.norm(st.colour[free][None] - self._colour[lost][:, None], axis=2)
        ratio = np.abs(np.log(np.maximum(st.area[free][None], 1.0)
                              / np.maximum(self._area[lost][:, None], 1.0)))
        dz = np.abs(st.depth[free][None] - self._depth[lost][:, None])
        known = (st.depth[free][None] > 0) & (self._depth[lost][:, None] > 0)
        ok = ((dist <= p.reid_gate) & (colour <= p.colour_tolerance)
              & (ratio <= np.log(p.reid_area_ratio)) & (~known | (dz <= p.reid_depth)))
        cost = np.where(ok, dist / p.reid_gate + colour / p.colour_tolerance + ratio, _BIG)
        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows, cols, strict=True):
            if cost[r, c] < _BIG:
                tracks[free[c]] = lost[r]

    # -- bookkeeping
    def _new(self) -> int:
        self.n_tracks += 1
        if self.n_tracks >= self._seen.shape[0]:
            self._grow()
        return self.n_tracks

    def _grow(self) -> None:
        for name in ("_seen", "_centroid", "_velocity", "_area", "_colour", "_depth",
                     "_colour_sum", "_count"):
            a = getattr(self, name)
            fill = -1 if name == "_seen" else 0
            extra = np.full((a.shape[0],) + a.shape[1:], fill, a.dtype)
            setattr(self, name, np.concatenate([a, extra]))

    def _record(self, labels: NDArray[np.int32], st: SegmentStats,
                tracks: NDArray[np.int64]) -> None:
        """Update each seen track's centroid, velocity, area, colour, depth; keep the map."""
        seen = tracks[1:]
        area = st.area[1:]
        m = self.n_tracks + 1
        tot = np.bincount(seen, area, minlength=m)
        here = np.flatnonzero(tot > 0)
        here = here[here > 0]
        w = area / np.maximum(tot[seen], 1.0)
        cen = np.stack([np.bincount(seen, w * st.centroid[1:, k], minlength=m)
                        for k in range(2)], axis=1)[here]
        col = np.stack([np.bincount(seen, w * st.colour[1:, k], minlength=m)
                        for k in range(3)], axis=1)[here]
        dep = np.bincount(seen, w * st.depth[1:], minlength=m)[here]
        old = self._seen[here] >= 0
        gap = np.maximum(self._frame - self._seen[here], 1)[:, None]
        move = np.where(old[:, None], (cen - self._centroid[here]) / gap, 0.0)
        a = self.params.velocity_smoothing
        self._velocity[here] = np.where(old[:, None], a * self._velocity[here] + (1 - a) * move,
                                        0.0)
        self._colour[here] = np.where(old[:, None], 0.5 * (self._colour[here] + col), col)
        self._centroid[here], self._area[here], self._depth[here] = cen, tot[here], dep
        self._seen[here] = self._frame
        self._colour_sum[here] += col
        self._count[here] += 1
        self._map = tracks[labels]
