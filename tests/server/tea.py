"""A task of one's own for the tests: "pour tea" with two actions, "lift" and "pour".

A hand (3-D, 100 Hz) rests at HOME, reaches the teapot's handle at theta (its position on the
table, (x, y) [m]) and lifts it 15 cm ("lift"), then carries it over the cup at CUP and tilts
it there ("pour"), with rests between. Events (30 Hz frames) mark contact changes: the grasp
in the middle of "lift", the tilt and the untilt of "pour" (two events close together), and a
few spurious ones. Paths are minimum-jerk between waypoints with a random speed and small
noise. :func:`segments` returns the actions separately, so a test can put them together in a
new order (:func:`assemble`).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FPS = 30.0
RATE = 100.0
HOME = np.array([0.0, -0.35, 0.25])
CUP = np.array([0.25, 0.15, 0.22])
ACTIONS = ("lift", "pour")


@dataclass(frozen=True)
class Piece:
    """One stretch of a recording: frames of events and the hand path on the 100 Hz clock."""

    name: str  # an action, or "rest"
    events: NDArray[np.uint8]  # (F,)
    path: NDArray[np.float64]  # (N, 3), N = round(F * RATE / FPS)


def _min_jerk(points: list[NDArray], frames: int) -> NDArray[np.float64]:
    n = int(round(frames * RATE / FPS))
    legs = len(points) - 1
    out = []
    for k in range(legs):
        m = n // legs + (1 if k < n % legs else 0)
        s = np.linspace(0.0, 1.0, m, endpoint=False)[:, None]
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        out.append(points[k] + blend * (points[k + 1] - points[k]))
    return np.concatenate(out)


def _piece(name: str, points: list[NDArray], frames: int, marks: list[float],
           rng: np.random.Generator) -> Piece:
    events = (rng.random(frames) < 0.01).astype(np.uint8)
    for m in marks:
        events[min(frames - 1, int(m * frames + rng.integers(-1, 2)))] = 1
    path = _min_jerk(points, frames) + 0.002 * rng.standard_normal((int(round(frames * RATE
                                                                              / FPS)), 3))
    return Piece(name, events, path)


def segments(theta: NDArray[np.float64], rng: np.random.Generator) -> dict[str, Piece]:
    """The two actions of one demonstration with the teapot at theta (x, y), and rests: at HOME
    before (``rest0``), holding the pot up between and after (``rest1``, ``rest2``), and at
    HOME again (``rest3``, for recordings put together anew)."""
    pot = np.array([theta[0], theta[1], 0.12])
    up = pot + np.array([0.0, 0.0, 0.15])
    over = CUP + np.array([0.0, 0.0, 0.12])
    speed = rng.uniform(0.85, 1.15)
    lift = _piece("lift", [HOME, pot, up], int(45 * speed), [0.5], rng)
    pour = _piece("pour", [up, over, over + [0.05, 0.0, -0.06], over, up],
                  int(60 * speed), [0.45, 0.6, 0.75], rng)
    rest = {f"rest{k}": _piece("rest", [p, p], int(rng.integers(15, 30)), [], rng)
            for k, p in enumerate((HOME, up, up, HOME))}
    return {"lift": lift, "pour": pour, **rest}


def assemble(pieces: list[Piece]) -> tuple[NDArray, NDArray, NDArray, list[dict]]:
    """Events (T,), times (N,) [s], path (N, 3) and the action labels [frames] of the pieces."""
    labels, frame = [], 0
    for p in pieces:
        if p.name != "rest":
            labels.append({"action": p.name, "start": frame, "end": frame + len(p.events)})
        frame += len(p.events)
    events = np.concatenate([p.events for p in pieces])
    path = np.concatenate([p.path for p in pieces])
    path = path[: int(np.floor((len(events) - 1) / FPS * RATE)) + 1]
    return events, np.arange(len(path)) / RATE, path, labels


def demonstration(theta: NDArray[np.float64], rng: np.random.Generator
                  ) -> tuple[NDArray, NDArray, NDArray, list[dict]]:
    """A whole demonstration: rest, lift, rest, pour, rest."""
    s = segments(theta, rng)
    return assemble([s["rest0"], s["lift"], s["rest1"], s["pour"], s["rest2"]])


def upload_files(events: NDArray, t: NDArray, path: NDArray, theta: NDArray | None = None
                 ) -> list[tuple[str, tuple[str, bytes]]]:
    """The multipart files of ``POST /api/recordings`` (loose trajectory.npz and events.json),
    with the object position theta or without it."""
    buf = io.BytesIO()
    arrays = {"t": t, "position": path}
    if theta is not None:
        arrays["object_position"] = np.asarray(theta, dtype=np.float64)
    np.savez(buf, **arrays)
    return [("files", ("trajectory.npz", buf.getvalue())),
            ("files", ("events.json", json.dumps(events.astype(int).tolist()).encode()))]


THETAS = np.array([[0.30, 0.00], [0.38, 0.08], [0.26, 0.12]])  # the teapot's (x, y) [m]
PLANTED = np.array([0.33, 0.05])


def upload(client, events: NDArray, t: NDArray, path: NDArray,
           theta: NDArray | None = None) -> str:
    """Upload one recording of "pour tea" over REST; its id."""
    r = client.post("/api/recordings", data={"task": "pour tea", "fps": "30"},
                    files=upload_files(events, t, path, theta))
    assert r.status_code == 201, r.text
    return r.json()["id"]


def teach(client) -> tuple[str, list[dict], int, dict[tuple[str, str], str]]:
    """Over REST: three labelled demonstrations (teapot at THETAS), a PSM and a PHMM of each
    action, and a fourth recording: a new demonstration's segments in a new order (pour, then
    lift) between rests at HOME, its teapot (PLANTED) not stored.

    Returns:
        The fourth recording's id, its true labels, its frames, and the model ids by
        (action, kind).
    """
    rng = np.random.default_rng(0)
    ids = []
    for theta in THETAS:
        events, t, path, labels = demonstration(theta, rng)
        rid = upload(client, events, t, path, theta)
        r = client.put(f"/api/recordings/{rid}/labels", json={"segments": labels})
        assert r.status_code == 200, r.text
        ids.append(rid)
    models = {}
    for action in ACTIONS:
        for kind in ("psm", "phmm"):
            r = client.post("/api/models", json={"kind": kind, "action": action,
                                                 "recordings": ids, "params": {"n_states": 5}})
            assert r.status_code == 201, r.text
            models[(action, kind)] = r.json()["id"]
    s = segments(PLANTED, np.random.default_rng(100))
    events, t, path, truth = assemble([s["rest0"], s["pour"], s["lift"], s["rest3"]])
    assert [seg["action"] for seg in truth] == ["pour", "lift"]  # the new order
    return upload(client, events, t, path), truth, len(events), models
