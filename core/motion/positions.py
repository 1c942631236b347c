"""Joint positions as CSV or NPY, named by a joint map -> a :class:`SkeletonStream`.

Position-only capture (a Kinect, a pose estimator, SMPL joints) comes as

- CSV: a header ``t,<joint>_x,<joint>_y,<joint>_z,...`` (``t`` in seconds, increasing; the
  joints in any order, named as in the joint map), then one row per sample;
- NPY: one array (T, J, 3) or (T, 3 J), the J joints in the map's order
  (:attr:`JointMap.joints`), sampled at a given ``rate`` [Hz].

Positions are scaled to metres by ``unit``, turned z up from ``up_axis`` and renamed by the map
(:mod:`core.motion.joint_maps`), deriving what it derives (COCO's pelvis = the hips' middle).
A NaN or inf is named by its sample and the file's own joint name. Sizes are checked before
anything is parsed: the file's bytes, the NPY header's shape and dtype.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from core.errors import RecordingFormatError
from core.motion.joint_maps import JointMap, apply_map, joint_map
from core.motion.skeleton import (
    MAX_RATE_HZ,
    REQUIRED_JOINTS,
    SkeletonStream,
    check_stream,
    unit_scale,
    z_up,
)
from core.motion.text_file import check_size

__all__ = ["MAX_POSITIONS_BYTES", "read_positions_csv", "parse_positions_csv",
           "read_positions_npy"]

MAX_POSITIONS_BYTES = 64 * 1024**2
_AXES = ("x", "y", "z")


def read_positions_csv(path: str | os.PathLike[str], *, joints: str | JointMap, unit: str = "m",
                       up_axis: str = "z", max_bytes: int = MAX_POSITIONS_BYTES,
                       max_frames: int = 1_000_000, required: Sequence[str] = REQUIRED_JOINTS,
                       name: str | None = None) -> SkeletonStream:
    """Read a CSV of joint positions (module docstring).

    Args:
        path: the ``.csv`` file.
        joints: the joint map, by name or given.
        unit: the positions' length unit (``"m"``, ``"cm"``, ``"mm"``, ``"inch"``).
        up_axis: ``"y"`` or ``"z"``.
        max_bytes: the largest file accepted [bytes].
        max_frames: the most samples accepted.
        required: canonical joints that must be present after mapping.
        name: how the file is called in messages.

    Raises:
        RecordingFormatError: too large, a bad header or cell (naming row and column), a
            joint the map does not know, NaN (naming sample and joint), a missing joint, the
            rate.
    """
    p = Path(path)
    where = name or p.name
    check_size(p, max_bytes, where)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingFormatError(f"{where}: not UTF-8 text ({exc})") from exc
    return parse_positions_csv(text, joints=joints, unit=unit, up_axis=up_axis,
                               max_frames=max_frames, required=required, where=where)


def parse_positions_csv(text: str, *, joints: str | JointMap, unit: str = "m",
                        up_axis: str = "z", max_frames: int = 1_000_000,
                        required: Sequence[str] = REQUIRED_JOINTS,
                        where: str = "positions.csv") -> SkeletonStream:
    """Parse the text of a joint-position CSV (as :func:`read_positions_csv`).

    Raises:
        RecordingFormatError: as :func:`read_positions_csv`.
    """
    scale, jmap = unit_scale(unit), _map(joints)
    rows = [r for r in csv.reader(io.StringIO(text)) if r]
    if len(rows) < 3:
        raise RecordingFormatError(f"{where}: a header and at least 2 rows are needed")
    if len(rows) - 1 > max_frames:
        raise RecordingFormatError(f"{where}: {len(rows) - 1} samples; at most {max_frames}")
    names = _header(rows[0], where)
    values = _cells(rows, where)
    pos = values[:, 1:].reshape(len(values), len(names), 3)
    return _stream(values[:, 0], pos, names, jmap, scale, up_axis, max_frames, required, where)


def _map(joints: str | JointMap) -> JointMap:
    return joint_map(joints) if isinstance(joints, str) else joints


def _header(header: list[str], where: str) -> list[str]:
    cols = [h.strip() for h in header]
    if cols[0] != "t" or (len(cols) - 1) % 3 or len(cols) < 4:
        raise RecordingFormatError(f"{where}: the header must be t, then <joint>_x, <joint>_y, "
                                   f"<joint>_z for each joint; got {cols[:7]}")
    names = []
    for i in range(1, len(cols), 3):
        joint = cols[i].rsplit("_", 1)[0]
        want = [f"{joint}_{a}" for a in _AXES]
        if cols[i:i + 3] != want:
            raise RecordingFormatError(f"{where}: columns {i + 1}-{i + 3} are {cols[i:i + 3]}; "
                                       f"expected {want}")
        names.append(joint)
    return names


def _cells(rows: list[list[str]], where: str) -> NDArray[np.float64]:
    width = len(rows[0])
    out = np.empty((len(rows) - 1, width))
    for k, row in enumerate(rows[1:]):
        if len(row) != width:
            raise RecordingFormatError(f"{where}: row {k + 2} has {len(row)} cells; the header "
                                       f"has {width}")
        try:
            out[k] = [float(c) for c in row]
        except ValueError as exc:
            raise RecordingFormatError(f"{where}: row {k + 2}: {exc}") from exc
    return out


def read_positions_npy(path: str | os.PathLike[str], *, joints: str | JointMap, rate: float,
                       unit: str = "m", up_axis: str = "z", max_bytes: int = MAX_POSITIONS_BYTES,
                       max_frames: int = 1_000_000, required: Sequence[str] = REQUIRED_JOINTS,
                       name: str | None = None) -> SkeletonStream:
    """Read an NPY of joint positions (T, J, 3) or (T, 3 J) in the map's joint order.

    Args:
        path: the ``.npy`` file (never unpickled).
        joints: the joint map, by name or given; J must equal its number of joints.
        rate: the sample rate [Hz]; sample k is at k / rate.
        unit: the positions' length unit.
        up_axis: ``"y"`` or ``"z"``.
        max_bytes: the largest file accepted [bytes].
        max_frames: the most samples accepted.
        required: canonical joints that must be present after mapping.
        name: how the file is called in messages.

    Raises:
        RecordingFormatError: too large, not an NPY, a shape that does not fit the map, a
            non-numeric dtype, NaN (naming sample and joint), a missing joint, the rate.
    """
    p = Path(path)
    where = name or p.name
    check_size(p, max_bytes, where)
    scale, jmap = unit_scale(unit), _map(joints)
    if not (np.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise RecordingFormatError(f"{where}: rate {rate!r} Hz must be in (0, {MAX_RATE_HZ:.0f}]")
    pos = _read_npy(p, len(jmap.joints), max_frames, where)
    t = np.arange(len(pos)) / rate
    return _stream(t, pos, list(jmap.joints), jmap, scale, up_axis, max_frames, required, where)


def _read_npy(path: Path, n_joints: int, max_frames: int, where: str) -> NDArray[np.float64]:
    """The array (T, J, 3), its header checked before its data are read."""
    try:
        with open(path, "rb") as fh:
            version = np.lib.format.read_magic(fh)
            shape, fortran, dtype = (np.lib.format.read_array_header_1_0(fh) if version == (1, 0)
                                     else np.lib.format.read_array_header_2_0(fh))
            ok = shape in ((shape[0], n_joints, 3), (shape[0], 3 * n_joints)) if shape else False
            if not ok or dtype.kind not in "fiu" or not 2 <= shape[0] <= max_frames:
                raise RecordingFormatError(
                    f"{where}: array {shape} {dtype}; expected numbers (T, {n_joints}, 3) or "
                    f"(T, {3 * n_joints}) with 2 <= T <= {max_frames} (the map's joints)")
            fh.seek(0)
            a = np.load(fh, allow_pickle=False)
    except RecordingFormatError:
        raise
    except (ValueError, OSError, EOFError) as exc:
        raise RecordingFormatError(f"{where}: not a readable NPY array ({exc})") from exc
    return np.asarray(a, dtype=np.float64).reshape(len(a), n_joints, 3)


def _stream(t: NDArray[np.float64], pos: NDArray[np.float64], names: list[str], jmap: JointMap,
            scale: float, up_axis: str, max_frames: int, required: Sequence[str],
            where: str) -> SkeletonStream:
    bad = np.argwhere(~np.isfinite(pos))
    if bad.size:
        k, j = int(bad[0][0]), int(bad[0][1])
        raise RecordingFormatError(f"{where}: NaN or inf at sample {k}, joint {names[j]!r}")
    canon, mapped = apply_map(jmap, names, pos, where=where)
    return check_stream(t, z_up(mapped * scale, up_axis), canon, max_frames=max_frames,
                        required=required, where=where)
