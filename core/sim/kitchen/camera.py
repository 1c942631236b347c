"""The kitchen's camera: a Kinect-like RGB-D sensor in front of the table, and its depth noise.

The camera looks at the table from the front (negative y); its vertical field of view is chosen
so that the objects' placement ranges and the hand's reach fill the 320x240 image
(docs/experiments/kitchen.md). Depth is the distance along the optical axis [m].
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = ["CAMERA_POS", "CAMERA_TARGET", "CAMERA_FOVY_DEG", "kinect_noise"]

CAMERA_POS = np.array([0.0, -0.68, 0.56])  # [m]
CAMERA_TARGET = np.array([0.0, 0.05, 0.02])  # [m]
CAMERA_FOVY_DEG = 32.0  # [deg] vertical field of view: the workspace fills the image


def kinect_noise(depth: NDArray[np.float32], rng: np.random.Generator, block: int = 4,
                 max_range: float = 3.0) -> NDArray[np.float32]:
    """Kinect-like depth: axial noise, disparity quantisation and holes at depth edges.

    Axial noise sigma(z) = 1.2e-3 + 1.9e-3 (z - 0.4)^2 m (Nguyen, Izadi, Lovell 2012), spatially
    correlated in ``block`` x ``block`` pixel patches (the sensor matches 9x9 windows);
    quantisation of the disparity gives depth steps of 2.85e-3 z^2 m; pixels on a depth
    discontinuity (>3 cm within 3x3) drop out with probability 0.5; beyond ``max_range`` or
    closer than 0.4 m there is no measurement. Missing pixels are 0.

    Args:
        depth: clean depth (H, W) [m].
        rng: random generator.
        block: correlation patch size [px].
        max_range: farthest measured depth [m].

    Returns:
        Noisy depth (H, W) float32 [m], 0 where there is no measurement.
    """
    h, w = depth.shape
    z = depth.astype(np.float32)
    hb, wb = -(-h // block), -(-w // block)
    patch = rng.standard_normal((hb, wb)).astype(np.float32)
    noise = np.repeat(np.repeat(patch, block, 0), block, 1)[:h, :w]
    sigma = 1.2e-3 + 1.9e-3 * (z - 0.4) ** 2
    noisy = z + sigma * noise
    step = 2.85e-3 * noisy**2
    noisy = np.round(noisy / step) * step
    edge = cv2.morphologyEx(z, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)) > 0.03
    drop = edge & (rng.random((h, w)) < 0.5)
    noisy[drop | (z > max_range) | (z < 0.4)] = 0.0
    return noisy.astype(np.float32)
