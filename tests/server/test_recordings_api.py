from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.io import load_recording, read_frame, save_recording
from server.app import create_app
from tests.server.conftest import files_on_disk, make_recording


def _zip_of(folder: Path, prefix: str = "rec/", extra: dict[str, bytes] | None = None) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for p in sorted(folder.iterdir()):
            zf.write(p, prefix + p.name)
        for name, data in (extra or {}).items():
            zf.writestr(name, data)
    return buf.getvalue()


def _npz(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _uploads(settings) -> set[str]:
    root = settings.data_dir
    return {f for f in files_on_disk(root) if not f.startswith("apprentice.sqlite3")}


def test_list_filter_and_page(client: TestClient) -> None:
    page = client.get("/api/recordings").json()
    assert page["total"] == 4 and [r["id"] for r in page["items"]][:2] == ["milk-00", "milk-01"]
    assert all(r["labelled"] for r in page["items"])
    milk = client.get("/api/recordings", params={"task": "milk", "limit": 2, "offset": 1}).json()
    assert milk["total"] == 3 and [r["id"] for r in milk["items"]] == ["milk-01", "milk-02"]
    assert client.get("/api/recordings", params={"source": "uploaded"}).json()["total"] == 0
    assert client.get("/api/recordings", params={"limit": 0}).status_code == 422


def test_get_and_frames(client: TestClient, embedded: Path) -> None:
    r = client.get("/api/recordings/milk-01").json()
    assert (r["frames"], r["fps"], r["has_video"]) == (60, 30.0, True)
    png = client.get("/api/recordings/milk-01/frames/7")
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    got = cv2.imdecode(np.frombuffer(png.content, np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1]
    expected = read_frame(load_recording(embedded / "milk-01"), 7)
    np.testing.assert_array_equal(got, expected)
    jpg = client.get("/api/recordings/milk-01/frames/7", params={"format": "jpeg"})
    assert jpg.headers["content-type"] == "image/jpeg"
    assert client.get("/api/recordings/milk-01/frames/60").status_code == 404
    assert "no video" in client.get("/api/recordings/peg-00/frames/0").json()["detail"]
    assert client.get("/api/recordings/nope").status_code == 404


def test_upload_a_zipped_folder(client: TestClient, tmp_path: Path, settings) -> None:
    folder = save_recording(tmp_path / "elsewhere", make_recording("mine", "bottle", seed=4))
    r = client.post("/api/recordings", files={"files": ("mine.zip", _zip_of(folder))})
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["task"] == "bottle" and body["source"] == "uploaded" and body["frames"] == 60
    assert client.get(f"/api/recordings/{body['id']}").json()["id"] == body["id"]
    labels = client.get(f"/api/recordings/{body['id']}/labels").json()["segments"]
    assert [s["action"] for s in labels] == ["reach", "pour", "withdraw"]
    stored = load_recording(settings.data_dir / "uploads" / body["id"])
    np.testing.assert_array_equal(stored.events, make_recording("x", seed=4).events)
    for name in ("rgb.mp4", "trajectory.npz", "events.npz"):  # kept byte for byte
        assert (stored.path / name).read_bytes() == (folder / name).read_bytes()
    assert not (settings.data_dir / "staging").exists() or not any(
        (settings.data_dir / "staging").iterdir())


def test_upload_loose_csv_and_json(client: TestClient) -> None:
    t = np.arange(0, 2.0, 0.01)
    csv_text = "t,x,y,z\n" + "\n".join(f"{a},{np.sin(a)},{np.cos(a)},0.5" for a in t)
    events = [0] * 60
    events[10] = events[40] = 1
    r = client.post("/api/recordings", data={"task": "box"}, files=[
        ("files", ("hand.csv", csv_text.encode())),
        ("files", ("events.json", json.dumps({"events": events}).encode()))])
    assert r.status_code == 201, r.text
    assert (r.json()["frames"], r.json()["has_trajectory"], r.json()["has_events"]) == (
        60, True, True)


def _video_bytes(tmp_path: Path, frames: int) -> bytes:
    path = tmp_path / "v.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (32, 24))
    for k in range(frames):
        writer.write(np.full((24, 32, 3), 10 * k % 255, np.uint8))
    writer.release()
    return path.read_bytes()


def test_upload_a_video_alone(client: TestClient, tmp_path: Path) -> None:
    r = client.post("/api/recordings", data={"task": "peg"},
                    files={"files": ("clip.avi", _video_bytes(tmp_path, 12))})
    assert r.status_code == 201, r.text
    rid = r.json()["id"]
    assert r.json()["frames"] == 12 and r.json()["has_video"]
    assert client.get(f"/api/recordings/{rid}/frames/11").status_code == 200


BAD_UPLOADS = {
    "wrong shape": ({"files": ("trajectory.npz", _npz(t=np.arange(10.0),
                                                      position=np.zeros((9, 3))))}, "position"),
    "NaN": ({"files": ("trajectory.npz", _npz(t=np.arange(10.0) / 10,
                                              position=np.full((10, 3), np.nan)))}, "NaN"),
    "object array": ({"files": ("events.npz", _npz(events=np.array([1, None], dtype=object)))},
                     "pickle"),
    "unreadable video": ({"files": ("clip.mp4", b"\x00\x00\x00 ftypisom" + b"x" * 500)},
                         "video"),
    "unknown file type": ({"files": ("notes.exe", b"MZ")}, "not accepted"),
    "events not binary": ({"files": ("events.json", b"[0, 2, 1]")}, "0/1"),
    "invalid UTF-8 JSON": ({"files": ("events.json", b"\xff\xfe[1]")}, "UTF-8"),
    "zero-length arrays": ({"files": ("trajectory.npz", _npz(t=np.zeros(0),
                                                             position=np.zeros((0, 3))))},
                           "samples"),
}


@pytest.mark.parametrize("case", sorted(BAD_UPLOADS))
def test_bad_uploads_are_4xx_and_leave_nothing(case: str, client: TestClient, settings) -> None:
    files, message = BAD_UPLOADS[case]
    before = _uploads(settings)
    r = client.post("/api/recordings", data={"task": "milk"}, files=files)
    assert 400 <= r.status_code < 500, r.text
    assert message.lower() in json.dumps(r.json()).lower()
    assert client.get("/api/recordings").json()["total"] == 4
    assert _uploads(settings) == before


def test_a_task_of_ones_own_is_accepted_and_a_bad_name_rejected(client: TestClient,
                                                                 settings) -> None:
    r = client.post("/api/recordings", data={"task": "pour tea"},
                    files={"files": ("events.json", b"[0, 1, 0]")})
    assert r.status_code == 201, r.text
    assert r.json()["task"] == "pour tea"
    assert "pour tea" in client.get("/api/recordings", params={"task": "pour tea"}).text
    before = _uploads(settings)
    r = client.post("/api/recordings", data={"task": "pour/tea"},
                    files={"files": ("events.json", b"[0, 1, 0]")})
    assert r.status_code == 422 and "pour/tea" in r.json()["detail"]
    assert _uploads(settings) == before


def test_zip_escaping_its_folder_is_rejected(client: TestClient, tmp_path: Path,
                                             settings) -> None:
    folder = save_recording(tmp_path / "x", make_recording("evil", seed=1))
    data = _zip_of(folder, prefix="", extra={"../../escape.txt": b"gotcha"})
    r = client.post("/api/recordings", files={"files": ("evil.zip", data)})
    assert r.status_code == 422 and "escapes" in r.json()["detail"]
    assert not (tmp_path / "escape.txt").exists() and not (settings.data_dir.parent /
                                                           "escape.txt").exists()
    assert _uploads(settings) == set()


def test_zip_bomb_is_rejected_before_extraction(tmp_path: Path, settings, embedded) -> None:
    app = create_app(settings.replace(studio=False, max_upload_bytes=2_000_000))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("rec/trajectory.npz", b"\0" * 50_000_000)
    assert len(buf.getvalue()) < 1_000_000
    with TestClient(app) as client:
        r = client.post("/api/recordings", files={"files": ("bomb.zip", buf.getvalue())})
        assert r.status_code == 413 and "limit" in r.json()["detail"]
    assert _uploads(settings) == set()


def test_too_large_is_413(tmp_path: Path, settings, embedded) -> None:
    app = create_app(settings.replace(studio=False, max_upload_bytes=100_000))
    with TestClient(app) as client:
        r = client.post("/api/recordings", data={"task": "milk"},
                        files={"files": ("events.json", b"[" + b"0," * 200_000 + b"1]")})
        assert r.status_code == 413
    assert _uploads(settings) == set()


def test_labels_round_trip_and_survive_a_restart(settings, embedded) -> None:
    segments = [{"action": "pour", "start": 10, "end": 30}, {"action": "reach", "start": 0,
                                                            "end": 12}]
    app = create_app(settings.replace(studio=False))
    with TestClient(app) as client:
        r = client.put("/api/recordings/milk-00/labels", json={"segments": segments})
        assert r.status_code == 200
    with TestClient(create_app(settings.replace(studio=False))) as client:
        got = client.get("/api/recordings/milk-00/labels").json()["segments"]
    assert got == sorted(segments, key=lambda s: s["start"])


@pytest.mark.parametrize(("segments", "reason"), [
    ([{"action": "pour", "start": 10, "end": 70}], "<= 60"),
    ([{"action": "pour", "start": 10, "end": 5}], "start < end"),
    ([{"action": "pour", "start": 0, "end": 20}, {"action": "pour", "start": 15, "end": 30}],
     "overlap"),
])
def test_bad_labels_are_422_with_the_reason(client: TestClient, segments, reason) -> None:
    before = client.get("/api/recordings/milk-00/labels").json()
    r = client.put("/api/recordings/milk-00/labels", json={"segments": segments})
    assert r.status_code == 422 and reason in r.json()["detail"]
    assert client.get("/api/recordings/milk-00/labels").json() == before


def test_delete_removes_row_and_files(client: TestClient, embedded: Path) -> None:
    assert client.delete("/api/recordings/milk-02").status_code == 204
    assert client.get("/api/recordings/milk-02").status_code == 404
    assert not (embedded / "milk-02").exists()
    assert client.delete("/api/recordings/milk-02").status_code == 404
