"""server.uploads: each uploaded file read once, the video decoded once and kept byte for byte."""

from __future__ import annotations

import io
import json
import zipfile
from collections import Counter
from dataclasses import fields
from pathlib import Path

import cv2
import numpy as np
import pytest

from core.errors import RecordingFormatError
from core.io import (
    CameraIntrinsics,
    Recording,
    RecordingLimits,
    Segment,
    iter_video,
    load_recording,
    read_rgb,
    save_recording,
)
from server.uploads import StagedFile, Staging, assemble_recording

T, H, W = 30, 24, 32


def _rgb() -> np.ndarray:
    y, x = np.mgrid[0:H, 0:W]
    return np.stack([np.stack([(x * 7 + k * 5) % 256, (y * 9) % 256, np.full_like(x, 8 * k)],
                              axis=-1) for k in range(T)]).astype(np.uint8)


def _source(root: Path) -> Path:
    """A valid recording folder, as a client would have it (mp4, npz, labels, camera)."""
    t = np.arange(0, (T - 1) / 30 + 1e-9, 0.01)
    rng = np.random.default_rng(1)
    rec = Recording(id="mine", task="cereal", source="generated", fps=30.0, frame_count=T,
                    labels=(Segment("reach", 0, 10), Segment("pour", 10, T)),
                    label_source="user", t=t, position=rng.normal(size=(len(t), 3)),
                    events=(rng.random(T) < 0.3).astype(np.uint8),
                    camera=CameraIntrinsics.from_fovy(W, H, 45.0), rgb=_rgb(),
                    depth=rng.uniform(0.5, 2, (T, H, W)).astype(np.float32))
    return save_recording(root, rec)


def _upload(tmp: Path, files: list[tuple[str, bytes]], task: str | None = None
            ) -> tuple[Recording, Path]:
    with Staging(tmp / "staging", 10**8) as staging:
        staged: list[StagedFile] = []
        for name, data in files:
            path = staging.new_path(name)
            path.write_bytes(data)
            staged += staging.unzip(path) if name.endswith(".zip") else [StagedFile(name, path)]
        return assemble_recording(staged, task=task, fps=None, target_root=tmp / "uploads",
                                  limits=RecordingLimits())


def _zip(folder: Path) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for p in sorted(folder.iterdir()):
            zf.write(p, f"{folder.name}/{p.name}")
    return buf.getvalue()


@pytest.fixture
def reads(monkeypatch) -> Counter:
    """Counts, by file name, every np.load, every video opened, every read_text and open."""
    counts: Counter = Counter()
    real_load, real_capture, real_read_text = np.load, cv2.VideoCapture, Path.read_text
    real_open = Path.open

    def load(file, *args, **kwargs):
        counts["np.load " + Path(getattr(file, "name", file)).name] += 1
        return real_load(file, *args, **kwargs)

    def capture(path, *args):
        counts["video " + Path(path).name] += 1
        return real_capture(path, *args)

    inside_read_text = []

    def read_text(self, *args, **kwargs):
        counts["text " + self.name] += 1
        inside_read_text.append(True)
        try:
            return real_read_text(self, *args, **kwargs)
        finally:
            inside_read_text.pop()

    def path_open(self, mode="r", *args, **kwargs):
        if not inside_read_text and not set(mode) & set("wax+"):
            counts["open " + self.name] += 1  # a text stream opened for reading
        return real_open(self, mode, *args, **kwargs)

    monkeypatch.setattr(np, "load", load)
    monkeypatch.setattr(cv2, "VideoCapture", capture)
    monkeypatch.setattr(Path, "read_text", read_text)
    monkeypatch.setattr(Path, "open", path_open)
    return counts


def _same_recording(a: Recording, b: Recording) -> None:
    for f in fields(Recording):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
            assert x.dtype == y.dtype, f.name
        else:
            assert x == y, f.name


def test_a_folder_upload_reads_each_file_once(tmp_path: Path, reads: Counter) -> None:
    data = _zip(_source(tmp_path / "client"))
    reads.clear()
    rec, folder = _upload(tmp_path, [("mine.zip", data)])
    assert reads == Counter({"text recording.json": 1, "np.load trajectory.npz": 1,
                             "np.load events.npz": 1, "np.load depth.npz": 1,
                             "video rgb.mp4": 1})
    _same_recording(rec, load_recording(folder))  # built from what validation read


def test_a_folder_upload_keeps_its_files_byte_for_byte(tmp_path: Path) -> None:
    source = _source(tmp_path / "client")
    rec, folder = _upload(tmp_path, [("mine.zip", _zip(source))], task="cereal")
    assert (rec.id, rec.source, rec.task) == (folder.name, "uploaded", "cereal")
    for name in ("rgb.mp4", "trajectory.npz", "events.npz", "depth.npz"):
        assert (folder / name).read_bytes() == (source / name).read_bytes(), name
    meta = json.loads((folder / "recording.json").read_text())
    assert meta["id"] == rec.id and meta["labels"] == [s.to_json() for s in rec.labels]


def test_an_uploaded_mp4_is_stored_byte_identical(tmp_path: Path, reads: Counter) -> None:
    clip = (_source(tmp_path / "client") / "rgb.mp4").read_bytes()
    events = json.dumps([0] * T).encode()
    reads.clear()
    rec, folder = _upload(tmp_path, [("clip.mp4", clip), ("events.json", events)], task="milk")
    assert reads == Counter({"video clip.mp4": 1, "text events.json": 1})  # nothing read back
    assert rec.files == ("events.npz", "rgb.mp4") and rec.frame_count == T
    assert (folder / "rgb.mp4").read_bytes() == clip
    _same_recording(rec, load_recording(folder))


def test_an_uploaded_avi_is_kept_as_avi(tmp_path: Path) -> None:
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (W, H))
    for frame in _rgb():
        writer.write(np.ascontiguousarray(frame[:, :, ::-1]))
    writer.release()
    rec, folder = _upload(tmp_path, [("clip.avi", path.read_bytes())], task="peg")
    assert rec.files == ("rgb.avi",) and (folder / "rgb.avi").read_bytes() == path.read_bytes()
    np.testing.assert_array_equal(read_rgb(rec), np.stack(list(iter_video(path))))


def test_loose_arrays_are_read_once_and_written_once(tmp_path: Path, reads: Counter) -> None:
    t = np.arange(0, 2.0, 0.01)
    csv_text = "t,x,y\n" + "\n".join(f"{a},{np.sin(a)},{np.cos(a)}" for a in t)
    buf = io.BytesIO()
    np.savez(buf, events=np.zeros(60, np.int64))
    reads.clear()
    rec, folder = _upload(tmp_path, [("hand.csv", csv_text.encode()),
                                     ("ev.npz", buf.getvalue())], task="box")
    assert reads == Counter({"open hand.csv": 1, "np.load ev.npz": 1})  # the CSV streamed
    assert rec.files == ("trajectory.npz", "events.npz") and rec.frame_count == 60
    _same_recording(rec, load_recording(folder))


def test_a_refused_loose_upload_leaves_nothing(tmp_path: Path) -> None:
    clip = (_source(tmp_path / "client") / "rgb.mp4").read_bytes()
    buf = io.BytesIO()  # depth of another size than the video: refused before any write
    np.savez(buf, depth=np.ones((T, H + 2, W), np.float32))
    (tmp_path / "uploads").mkdir()
    with pytest.raises(RecordingFormatError, match="differs from camera"):
        _upload(tmp_path, [("clip.mp4", clip), ("d.npz", buf.getvalue())], task="milk")
    assert list((tmp_path / "uploads").iterdir()) == []
    assert list((tmp_path / "staging").iterdir()) == []
