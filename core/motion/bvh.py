"""BVH motion capture (Biovision Hierarchy) -> a :class:`SkeletonStream`.

The file is tokenised by the ``bvh`` package from the package index (its hierarchy: joints,
offsets, channels, end sites; the frame count and time; the frames' values as text); forward
kinematics is done here, vectorised over the frames:

- a joint's rotation channels, in the order listed (``Zrotation Xrotation Yrotation``), give
  R_local = R_Z(a) R_X(b) R_Y(c) in degrees (intrinsic rotations: scipy's ``"ZXY"``);
- a joint with position channels takes them as its translation from the parent (they replace
  its OFFSET, as Blender's importer reads them); else the OFFSET is the translation;
- R_j = R_parent R_local and p_j = p_parent + R_parent t_local; an ``End Site`` is the point
  p_j + R_j offset, named ``<joint>_end``.

Positions are scaled to metres by ``unit`` (:data:`core.motion.skeleton.LENGTH_UNITS`; CMU's
BVH files are in inches x 0.45 in some conversions, so the unit is always stated, never
guessed), turned z up from ``up_axis`` and renamed by a joint map
(:mod:`core.motion.joint_maps`, ``bvh`` by default: CMU and Mixamo names); joints the map does
not know (fingers, end sites) are left out. Sample k is at k times the file's ``Frame Time``.

The stream has no orientations: a BVH's rest pose (all channels zero) is the file's own, often a
T-pose, with bone axes that vary between exporters, so its rotations are not measured from the
calibration pose; body-part frames come from the joints' positions.

Sizes are checked before reading: the file's bytes (:data:`MAX_BVH_BYTES`), then the declared
frame count and the joints before any value is converted. The ``bvh`` package tokenises the
header only (HIERARCHY to the ``Frame Time:`` line); the frames, the bulk of a file, are
counted line by line and converted by numpy's C parser, so a file costs about its own size
twice and not the tokeniser's 30 times.
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from bvh import Bvh, BvhNode
from numpy.typing import NDArray

from core.errors import RecordingFormatError
from core.motion.joint_maps import JointMap, apply_map, joint_map
from core.motion.skeleton import (
    REQUIRED_JOINTS,
    SkeletonStream,
    check_stream,
    unit_scale,
    z_up,
)
from core.motion.text_file import read_text

__all__ = ["BvhJoint", "MAX_BVH_BYTES", "MAX_BVH_JOINTS", "read_bvh", "parse_bvh",
           "bvh_positions"]

MAX_BVH_BYTES = 16 * 1024**2
"""The largest BVH accepted: the tokeniser holds every value as a string, about 30 times the
file's size in memory (measured: a 5.8 MB file, 7200 frames of 31 joints, 3.3 s)."""
MAX_BVH_JOINTS = 512
_CHANNELS = {f"{a}{kind}" for a in "XYZ" for kind in ("position", "rotation")}


@dataclass(frozen=True)
class BvhJoint:
    """One joint of a BVH hierarchy.

    Attributes:
        name: its name.
        parent: index of its parent in the hierarchy's joint list, -1 for the root.
        offset: (3,) translation from the parent, file units.
        channels: channel names in the file's order.
        first: index of its first channel in a frame's values.
        end_sites: (E, 3) offsets of its end sites.
    """

    name: str
    parent: int
    offset: NDArray[np.float64]
    channels: tuple[str, ...]
    first: int
    end_sites: NDArray[np.float64]


def read_bvh(path: str | os.PathLike[str], *, unit: str, up_axis: str = "y",
             joints: str | JointMap = "bvh", max_bytes: int = MAX_BVH_BYTES,
             max_frames: int = 1_000_000, required: Sequence[str] = REQUIRED_JOINTS,
             name: str | None = None) -> SkeletonStream:
    """Read a BVH file into a skeleton stream (module docstring).

    Args:
        path: the ``.bvh`` file.
        unit: the file's length unit (``"cm"``, ``"m"``, ``"mm"``, ``"inch"``).
        up_axis: the file's up axis, ``"y"`` or ``"z"``.
        joints: the joint map (a name of :data:`core.motion.joint_maps.JOINT_MAPS` or a map).
        max_bytes: the largest file accepted [bytes].
        max_frames: the most frames accepted.
        required: canonical joints that must be present after mapping.
        name: how the file is called in messages (default its file name).

    Raises:
        RecordingFormatError: too large, not a BVH, a frame count that disagrees with the
            frames, a bad channel, NaN (naming the frame and joint), a missing joint, the rate.
    """
    p = Path(path)
    where = name or p.name
    text = read_text(p, max_bytes, where)
    return parse_bvh(text, unit=unit, up_axis=up_axis, joints=joints, max_frames=max_frames,
                     required=required, where=where)


def parse_bvh(text: str, *, unit: str, up_axis: str = "y", joints: str | JointMap = "bvh",
              max_frames: int = 1_000_000, required: Sequence[str] = REQUIRED_JOINTS,
              where: str = "motion.bvh") -> SkeletonStream:
    """Parse the text of a BVH file (as :func:`read_bvh`).

    Raises:
        RecordingFormatError: as :func:`read_bvh`.
    """
    scale = unit_scale(unit)
    jmap = joint_map(joints) if isinstance(joints, str) else joints
    doc, frames = _tokenise(text, where)
    hierarchy, frame_time, values = _contents(doc, frames, max_frames, where)
    names, pos = bvh_positions(hierarchy, values)
    canon, mapped = apply_map(jmap, names, pos, where=where, strict=False)
    t = np.arange(len(values)) * frame_time
    return check_stream(t, z_up(mapped * scale, up_axis), canon, max_frames=max_frames,
                        required=required, where=where)


_FRAME_TIME = re.compile(r"^[ \t]*MOTION\b.*?^[ \t]*Frame Time:[^\n]*\n?", re.M | re.S)


def _tokenise(text: str, where: str) -> tuple[Bvh, str]:
    """The header tokenised (HIERARCHY to the ``Frame Time:`` line) and the frames' text."""
    if "HIERARCHY" not in text[:4096] or "MOTION" not in text:
        raise RecordingFormatError(f"{where}: not a BVH file (HIERARCHY ... MOTION ...)")
    found = _FRAME_TIME.search(text)
    if found is None:
        raise RecordingFormatError(f"{where}: the BVH header is incomplete (no 'Frame Time:' "
                                   "line after MOTION)")
    try:
        doc = Bvh(text[:found.end()] + "\n")  # its tokeniser drops a last line without one
    except (LookupError, ValueError, AttributeError, TypeError, RecursionError) as exc:
        raise RecordingFormatError(f"{where}: the BVH hierarchy cannot be read ({exc!r})") from exc
    return doc, text[found.end():]


def _contents(doc: Bvh, frames: str, max_frames: int, where: str
              ) -> tuple[list[BvhJoint], float, NDArray[np.float64]]:
    """The hierarchy, the frame time [s] and the frames' values (T, channels)."""
    try:
        nodes = doc.get_joints()
        declared, frame_time = doc.nframes, doc.frame_time
    except (LookupError, ValueError, StopIteration, RecursionError) as exc:
        raise RecordingFormatError(f"{where}: the BVH header is incomplete ({exc!r})") from exc
    if len(nodes) > MAX_BVH_JOINTS:
        raise RecordingFormatError(f"{where}: {len(nodes)} joints; at most {MAX_BVH_JOINTS}")
    if not 2 <= declared <= max_frames:
        raise RecordingFormatError(f"{where}: Frames: {declared}; 2 to {max_frames} allowed")
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise RecordingFormatError(f"{where}: Frame Time {frame_time} must be > 0 seconds")
    hierarchy = _hierarchy(nodes, where)
    width = sum(len(j.channels) for j in hierarchy)
    values = _frame_values(frames, declared, width, where)
    _check_finite(values, hierarchy, where)
    return hierarchy, frame_time, values


def _frame_values(frames: str, declared: int, width: int, where: str) -> NDArray[np.float64]:
    """The frames' values (declared, width): rows counted and measured before conversion."""
    rows = 0
    for k, line in enumerate(ln for ln in frames.splitlines() if ln.strip()):
        n = len(line.split())
        if n != width:
            raise RecordingFormatError(f"{where}: frame {k} has {n} values; the hierarchy has "
                                       f"{width} channels")
        rows += 1
    if rows != declared:
        raise RecordingFormatError(f"{where}: the header declares {declared} frames, the file "
                                   f"has {rows}")
    try:
        values = np.loadtxt(io.StringIO(frames), dtype=np.float64, comments=None, ndmin=2)
    except ValueError as exc:
        raise RecordingFormatError(f"{where}: a frame value is not a number ({exc})") from exc
    return values.reshape(declared, width)


def _hierarchy(nodes: list[BvhNode], where: str) -> list[BvhJoint]:
    index = {id(n): i for i, n in enumerate(nodes)}
    out, first = [], 0
    for node in nodes:
        if len(node.value) != 2:
            raise RecordingFormatError(f"{where}: a joint is declared as {node.value}; expected "
                                       "'ROOT <name>' or 'JOINT <name>'")
        try:
            channels = tuple(node["CHANNELS"] or ())
            offset = _vector(node["OFFSET"])
            ends = [_vector(e["OFFSET"]) for e in node.filter("End")]
        except (LookupError, ValueError, TypeError) as exc:
            raise RecordingFormatError(f"{where}: joint {node.name!r} lacks a valid OFFSET or "
                                       f"CHANNELS ({exc!r})") from exc
        if not channels or int(channels[0]) != len(channels) - 1:
            raise RecordingFormatError(f"{where}: joint {node.name!r}: CHANNELS must give their "
                                       "count and then as many names")
        names = channels[1:]
        unknown = [c for c in names if c not in _CHANNELS]
        if unknown:
            raise RecordingFormatError(f"{where}: joint {node.name!r} has channels {unknown}; "
                                       f"known: {sorted(_CHANNELS)}")
        rotations = [c for c in names if c.endswith("rotation")]
        if len(set(names)) != len(names) or len(rotations) > 3:
            raise RecordingFormatError(f"{where}: joint {node.name!r} repeats a channel or has "
                                       f"more than 3 rotations: {list(names)}")
        parent = index.get(id(node.parent), -1)
        out.append(BvhJoint(node.name, parent, offset, names, first,
                            np.array(ends).reshape(-1, 3)))
        first += len(names)
    return out


def _vector(tokens: list[str] | None) -> NDArray[np.float64]:
    if tokens is None or len(tokens) != 3:
        raise ValueError(f"an offset has three numbers, got {tokens}")
    v = np.array([float(x) for x in tokens])
    if not np.isfinite(v).all():
        raise ValueError(f"offset {tokens} is not finite")
    return v


def _check_finite(values: NDArray[np.float64], hierarchy: list[BvhJoint], where: str) -> None:
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        k, c = (int(v) for v in bad[0])
        joint = next(j for j in hierarchy if j.first <= c < j.first + len(j.channels))
        raise RecordingFormatError(f"{where}: frame {k} has NaN or inf in joint "
                                   f"{joint.name!r} ({joint.channels[c - joint.first]})")


def bvh_positions(hierarchy: list[BvhJoint], values: NDArray[np.float64]
                  ) -> tuple[list[str], NDArray[np.float64]]:
    """Forward kinematics of every joint and end site (module docstring), file units.

    Args:
        hierarchy: the joints, parents before children.
        values: (T, channels) the frames' values.

    Returns:
        Names (joints, then ``<joint>_end`` for end sites) and positions (T, N, 3).
    """
    T = len(values)
    rot: list[NDArray[np.float64]] = []  # (T, 3, 3) each joint's rotation in the file's frame
    pos: list[NDArray[np.float64]] = []
    names, points = [], []
    for j in hierarchy:
        local_r, local_t = _local(j, values)
        if j.parent < 0:
            r, p = local_r, np.broadcast_to(local_t, (T, 3)).copy()
        else:
            r = rot[j.parent] @ local_r
            p = pos[j.parent] + _apply(rot[j.parent], local_t)
        rot.append(r)
        pos.append(p)
        names.append(j.name)
        points.append(p)
    for j, r, p in zip(hierarchy, rot, pos, strict=True):
        for e, offset in enumerate(j.end_sites):
            names.append(f"{j.name}_end" if e == 0 else f"{j.name}_end{e}")
            points.append(p + _apply(r, offset))
    return names, np.stack(points, axis=1)


def _apply(r: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotations (T, 3, 3) applied to a vector (3,) or to vectors (T, 3): (T, 3)."""
    return (r @ v[..., None])[..., 0]


def _axis_rotation(axis: str, degrees: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotations (T, 3, 3) about the x, y or z axis by angles (T,) [deg]."""
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((len(a), 3, 3))
    i, k = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    m[:, 3 - i - k, 3 - i - k] = 1.0
    m[:, i, i] = m[:, k, k] = c
    m[:, i, k], m[:, k, i] = -s, s
    return m


def _local(j: BvhJoint, values: NDArray[np.float64]
           ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A joint's rotations (T, 3, 3) and translations (T, 3) or (3,) from its channels.

    The rotation channels are intrinsic Euler angles in the listed order: R = R_a1 R_a2 R_a3.
    """
    cols = {c: values[:, j.first + i] for i, c in enumerate(j.channels)}
    r = np.broadcast_to(np.eye(3), (len(values), 3, 3))
    for c in j.channels:
        if c.endswith("rotation"):
            r = r @ _axis_rotation(c[0], cols[c])
    if any(c.endswith("position") for c in j.channels):
        t = np.stack([cols.get(f"{a}position", np.zeros(len(values))) for a in "XYZ"], axis=1)
        return r, t
    return r, j.offset
