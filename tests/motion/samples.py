"""Small motion files for the upload tests: a whole body in BVH with CMU's joint names."""

from __future__ import annotations

import numpy as np

# name, parent, offset [cm] (y up, the person facing +z, left = +x)
BODY = [
    ("Hips", None, (0, 0, 0)), ("LeftUpLeg", "Hips", (9, 0, 0)),
    ("LeftLeg", "LeftUpLeg", (0, -43, 0)),
    ("LeftFoot", "LeftLeg", (0, -42, 0)), ("LeftToeBase", "LeftFoot", (0, -5, 12)),
    ("RightUpLeg", "Hips", (-9, 0, 0)), ("RightLeg", "RightUpLeg", (0, -43, 0)),
    ("RightFoot", "RightLeg", (0, -42, 0)), ("RightToeBase", "RightFoot", (0, -5, 12)),
    ("Spine", "Hips", (0, 10, 0)), ("Spine1", "Spine", (0, 15, 0)), ("Neck", "Spine1", (0, 20, 0)),
    ("Head", "Neck", (0, 10, 0)), ("LeftArm", "Spine1", (19, 17, 0)),
    ("LeftForeArm", "LeftArm", (0, -30, 0)), ("LeftHand", "LeftForeArm", (0, -27, 0)),
    ("RightArm", "Spine1", (-19, 17, 0)), ("RightForeArm", "RightArm", (0, -30, 0)),
    ("RightHand", "RightForeArm", (0, -27, 0)),
]


def body_bvh(frames: int = 60, frame_time: float = 1 / 120, nan_at: int | None = None) -> str:
    """A BVH of BODY: the hips walk forward along +z at 0.5 m/s, the left knee bends; the
    other joints keep zero rotations. Channels: the root's 6, every other joint 3 (Z X Y)."""
    children: dict[str | None, list[str]] = {}
    for name, parent, _ in BODY:
        children.setdefault(parent, []).append(name)
    offsets = {n: o for n, _, o in BODY}
    lines = ["HIERARCHY"]

    def joint(name: str, depth: int) -> None:
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {' '.join(str(float(v)) for v in offsets[name])}")
        channels = ("6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if depth == 0
                    else "3 Zrotation Xrotation Yrotation")
        lines.append(f"{pad}  CHANNELS {channels}")
        for child in children.get(name, []):
            joint(child, depth + 1)
        if name not in children:
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET 0.0 -5.0 0.0",
                          pad + "  }"])
        lines.append(pad + "}")

    joint("Hips", 0)
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {frame_time}"]
    names = [n for n, _, _ in BODY]
    for k in range(frames):
        row = np.zeros(6 + 3 * (len(names) - 1))
        row[:3] = (0.0, 95.0, 50.0 * k * frame_time)
        knee = 6 + 3 * (names.index("LeftLeg") - 1)
        row[knee + 1] = 40.0 * np.sin(np.pi * k / frames)  # Xrotation of the left knee [deg]
        if nan_at == k:
            row[knee + 1] = np.nan
        lines.append(" ".join(f"{v:.6f}" for v in row))
    return "\n".join(lines) + "\n"
