"""Motion files a person might upload, written for tests from real motion capture.

:func:`standing_bvh` writes a BVH (y up, centimetres, CMU/Mixamo joint names) of a person
standing still in the pose of the first frame of a real DeepMimic clip: every joint's offset is
its position relative to its parent in that frame, every rotation channel is zero, the root's
position channels hold the pelvis's place.
"""

from __future__ import annotations

import numpy as np

from core.motion import read_deepmimic
from core.motion.examples import clip_path

# BVH joint -> (canonical joint whose position it takes, children)
_TREE: dict[str, tuple[str, tuple[str, ...]]] = {
    "Hips": ("pelvis", ("Spine", "LeftUpLeg", "RightUpLeg")),
    "Spine": ("spine", ("Neck", "LeftArm", "RightArm")),
    "Neck": ("neck", ()),
    "LeftArm": ("l_shoulder", ("LeftForeArm",)), "LeftForeArm": ("l_elbow", ("LeftHand",)),
    "LeftHand": ("l_wrist", ()),
    "RightArm": ("r_shoulder", ("RightForeArm",)), "RightForeArm": ("r_elbow", ("RightHand",)),
    "RightHand": ("r_wrist", ()),
    "LeftUpLeg": ("l_hip", ("LeftLeg",)), "LeftLeg": ("l_knee", ("LeftFoot",)),
    "LeftFoot": ("l_ankle", ()),
    "RightUpLeg": ("r_hip", ("RightLeg",)), "RightLeg": ("r_knee", ("RightFoot",)),
    "RightFoot": ("r_ankle", ()),
}


def _y_up_cm(p: np.ndarray) -> np.ndarray:
    """A z-up point [m] in a y-up frame [cm] (the inverse of core.motion.z_up for "y")."""
    return np.array([p[0], p[2], -p[1]]) * 100.0


def standing_bvh(seconds: float = 2.0, fps: float = 30.0, clip: str = "punch") -> str:
    """The text of a BVH of a person standing still (module docstring)."""
    stream = read_deepmimic(clip_path(clip))
    pose = {name: stream.positions[0, i] for i, name in enumerate(stream.joints)}
    lines = ["HIERARCHY"]

    def joint(name: str, parent: str | None, depth: int) -> None:
        pad = "  " * depth
        canon, children = _TREE[name]
        offset = _y_up_cm(pose[canon] - (pose[_TREE[parent][0]] if parent else 0.0))
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {offset[0]:.4f} {offset[1]:.4f} {offset[2]:.4f}")
        channels = ("6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
                    if parent is None else "3 Zrotation Xrotation Yrotation")
        lines.append(f"{pad}  CHANNELS {channels}")
        for child in children:
            joint(child, name, depth + 1)
        if not children:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 0 1", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    joint("Hips", None, 0)
    frames = int(round(seconds * fps))
    n_channels = 6 + 3 * (len(_TREE) - 1)
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {1.0 / fps:.6f}"]
    root = _y_up_cm(pose["pelvis"])
    lines += [" ".join([f"{v:.4f}" for v in root] + ["0"] * (n_channels - 3))] * frames
    return "\n".join(lines) + "\n"
