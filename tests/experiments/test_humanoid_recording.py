"""The humanoid imitates a recording's skeleton: checked before queueing, then run."""

from dataclasses import replace

import numpy as np
import pytest

from core.config import make_config
from core.errors import InvalidData
from core.experiments.humanoid import HumanoidConfig, check_demonstration, run_humanoid
from core.experiments.humanoid.motions import CLIPS
from core.experiments.humanoid.sources import clip_stream
from core.io import load_recording, motion_recording, save_recording
from core.motion import SkeletonStream


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    stream = clip_stream(CLIPS["jump_crouch"])  # 0.72 s of real motion capture at 60 Hz
    rec = motion_recording(stream, rec_id="crouch-01", task="crouch")
    root = tmp_path_factory.mktemp("recordings")
    return load_recording(save_recording(root, rec, tasks=None))


def _config(rec, **demo):
    return make_config(HumanoidConfig, {"demonstration": {"recording": rec.id,
                                                          "path": str(rec.path), **demo},
                                        "learner": {"iterations": 1, "rollouts": 1,
                                                    "n_best": 1}})


def test_a_segment_with_a_skeleton_passes_the_check(recording):
    check_demonstration(_config(recording), recording)
    check_demonstration(_config(recording, start=0, end=36), recording)  # 0.6 s at 60 fps


def test_a_segment_too_short_is_refused_naming_its_length(recording):
    with pytest.raises(InvalidData, match=r"lasts 0\.\d+ s; the humanoid needs at least 0\.5"):
        check_demonstration(_config(recording, start=0, end=20), recording)


def test_a_recording_without_a_skeleton_is_refused(recording):
    bare = replace(recording, skeleton=None)
    with pytest.raises(InvalidData, match="has no skeleton"):
        check_demonstration(_config(recording), bare)


def test_a_skeleton_without_the_ankles_is_refused_naming_the_joint(recording):
    sk = recording.skeleton
    keep = [j for j, name in enumerate(sk.joints) if name not in ("l_ankle", "l_toe")]
    cut = SkeletonStream(sk.t, sk.positions[:, keep], tuple(sk.joints[j] for j in keep),
                         None if sk.orientations is None else sk.orientations[:, keep])
    with pytest.raises(InvalidData, match="no joint 'l_ankle'"):
        check_demonstration(_config(recording), replace(recording, skeleton=cut))


def test_the_run_imitates_the_recordings_segment(recording):
    result = run_humanoid(_config(recording))
    [m] = result.motions
    assert m.motion == f"{recording.id}[0:{recording.frame_count}]"
    assert "crouch-01" in m.source
    duration = recording.skeleton.t[-1] - recording.skeleton.t[0]
    assert m.t[-1] == pytest.approx(np.floor(duration * 30) / 30)  # the data's own duration
    assert not m.balanced.fell  # a real crouch, both feet planted
