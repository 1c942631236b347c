"""Human motion: skeleton streams (joint positions over time) and what reads or builds them."""

from core.motion.skeleton import (
    JOINTS,
    MAX_JOINTS,
    MAX_RATE_HZ,
    REQUIRED_JOINTS,
    SkeletonStream,
    check_stream,
    z_up,
)

__all__ = ["JOINTS", "MAX_JOINTS", "MAX_RATE_HZ", "REQUIRED_JOINTS", "SkeletonStream",
           "check_stream", "z_up"]
