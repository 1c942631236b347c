"""Train models from labelled segments and use them on recordings (the models resource).

Kinds: ``psm`` (events of the action's segments, Eq. (6)-(14)), ``dmp`` and ``aldmp`` (the
hand path of one segment, Eq. (17)-(53)), ``phmm`` (hand paths of all segments with the object
position as parameter, Appendix A). Each kind takes a few ``params``; an unknown one is an
error. Training is quick enough to run in the request (a thread of the server's pool).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.errors import InvalidData, InvalidParameter, NotFound
from core.io import Recording, segment_samples
from core.io.labels import Segment
from core.semantic.psm import PSM, log_likelihood, train_psm
from core.semantic.subsequence import score_subsequences
from core.trajectory import ALDMP, DMP

__all__ = ["KINDS", "Trained", "train_model", "recognize", "PARAMS"]

PARAMS: dict[str, dict[str, Any]] = {
    "psm": {"n_states": 10, "eps": 0.01},
    "dmp": {"n_basis": 30, "example": 0},
    "aldmp": {"n_basis": 30, "example": 0},
    "phmm": {"n_states": 8, "n_iter": 30, "seed": 0},
}
KINDS = tuple(PARAMS)


@dataclass(frozen=True)
class Trained:
    """A trained model's JSON body and a short summary for listings."""

    body: dict[str, Any]
    summary: dict[str, Any]
    params: dict[str, Any]


def check_params(kind: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Merge ``params`` over the kind's defaults, checking names and types.

    Raises:
        InvalidParameter: an unknown kind or parameter, or a value of the wrong type.
    """
    if kind not in PARAMS:
        raise InvalidParameter(f"model kind {kind!r} is unknown; use one of {KINDS}")
    defaults = PARAMS[kind]
    unknown = sorted(set(params) - set(defaults))
    if unknown:
        raise InvalidParameter(f"unknown params {unknown} for {kind}; known: {sorted(defaults)}")
    out = dict(defaults)
    for key, value in params.items():
        want = type(defaults[key])
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidParameter(f"param {key}={value!r} must be a number")
        if want is int and (not float(value).is_integer()):
            raise InvalidParameter(f"param {key}={value!r} must be an integer")
        out[key] = want(value)
    return out


def train_model(kind: str, segments: Sequence[tuple[Recording, Segment]],
                params: Mapping[str, Any]) -> Trained:
    """Train a model of one action from its labelled segments.

    Raises:
        InvalidParameter: bad kind or params.
        InvalidData: segments without the data the kind needs, or too short.
    """
    p = check_params(kind, params)
    return _TRAINERS[kind](segments, p)


def _events(rec: Recording, seg: Segment) -> np.ndarray:
    if rec.events is None:
        raise InvalidData(f"recording {rec.id!r} has no events: a PSM needs events")
    return rec.events[seg.start:seg.end]


def _path(rec: Recording, seg: Segment) -> tuple[np.ndarray, np.ndarray]:
    if rec.position is None or rec.t is None:
        raise InvalidData(f"recording {rec.id!r} has no trajectory: this model needs one")
    sl = segment_samples(rec, seg)
    t, y = rec.t[sl], rec.position[sl]
    if len(t) < 4:
        raise InvalidData(f"segment {seg.action!r} [{seg.start}, {seg.end}) of {rec.id!r} has "
                          f"{len(t)} trajectory samples; at least 4 are needed")
    return t - t[0], y


def _train_psm(segments, p) -> Trained:
    psm = train_psm([_events(r, s) for r, s in segments], p["n_states"], p["eps"])
    body = {"psm": psm.to_dict()}
    summary = {"n_examples": psm.n_examples, "p_event": psm.p_event.tolist()}
    return Trained(body, summary, p)


def _pick(segments, p) -> tuple[Recording, Segment]:
    if not 0 <= p["example"] < len(segments):
        raise InvalidParameter(f"example={p['example']} must index one of the "
                               f"{len(segments)} segments")
    return segments[p["example"]]


def _train_dmp(segments, p) -> Trained:
    rec, seg = _pick(segments, p)
    t, y = _path(rec, seg)
    dmp = DMP.fit(t, y, n_basis=p["n_basis"])
    roll = dmp.rollout(dt=float(np.median(np.diff(t))), t_end=float(t[-1]))
    replay = np.stack([np.interp(t, roll.t, roll.position[0, :, d]) for d in range(y.shape[1])],
                      axis=1)
    rmse = float(np.sqrt(np.mean((replay - y) ** 2)))
    return Trained({"dmp": dmp.to_dict()},
                   {"duration_s": float(t[-1]), "dofs": int(y.shape[1]), "rmse_m": rmse,
                    "source": {"recording": rec.id, "start": seg.start, "end": seg.end}}, p)


def _train_aldmp(segments, p) -> Trained:
    rec, seg = _pick(segments, p)
    t, y = _path(rec, seg)
    model = ALDMP.fit(t, y, n_basis=p["n_basis"])
    x = np.linspace(1.0, float(np.exp(-model.gains.alpha_x)), 100)
    speed = model.sigma_dot(x)
    return Trained({"aldmp": model.to_dict()},
                   {"duration_s": float(t[-1]), "dofs": int(y.shape[1]),
                    "speed_profile": {"x": x.tolist(), "sigma_dot": np.ravel(speed).tolist()},
                    "source": {"recording": rec.id, "start": seg.start, "end": seg.end}}, p)


def _train_phmm(segments, p) -> Trained:
    try:
        from core.trajectory import phmm
    except ImportError as exc:
        raise NotFound("PHMM training is not available in this build") from exc
    seqs, thetas = [], []
    for rec, seg in segments:
        _, y = _path(rec, seg)
        if rec.object_position is None:
            raise InvalidData(f"recording {rec.id!r} has no object_position (the PHMM's theta)")
        seqs.append(y)
        thetas.append(rec.object_position)
    model = phmm.fit_phmm(seqs, np.stack(thetas), n_states=p["n_states"], n_iter=p["n_iter"],
                          rng=np.random.default_rng(p["seed"]))
    return Trained({"phmm": model.to_dict()}, {"n_examples": len(seqs)}, p)


_TRAINERS: dict[str, Callable[..., Trained]] = {
    "psm": _train_psm, "dmp": _train_dmp, "aldmp": _train_aldmp, "phmm": _train_phmm,
}


def recognize(kind: str, body: Mapping[str, Any], rec: Recording, *, top: int = 5,
              min_length: int | None = None, max_length: int | None = None) -> dict[str, Any]:
    """Score a recording with a model and, for a PSM, find the best windows.

    Raises:
        InvalidParameter: the model kind cannot recognise, or bad window lengths.
        InvalidData: the recording lacks what the model reads.
    """
    if kind != "psm":
        raise InvalidParameter(f"recognition is implemented for psm models, not {kind!r}")
    psm = PSM.from_dict(body["psm"])
    if rec.events is None:
        raise InvalidData(f"recording {rec.id!r} has no events to recognise")
    n = len(rec.events)
    lo = min_length or max(2, psm.n_states)
    hi = max_length or n
    if not lo <= hi:
        raise InvalidParameter(f"min_length={lo} must be <= max_length={hi}")
    windows = score_subsequences(psm, rec.events, lo, min(hi, n)).top(top)
    return {
        "log_likelihood": log_likelihood(psm, rec.events),
        "segments": [{"start": s, "end": e, "log_likelihood": v}
                     for s, e, v in windows.as_tuples()],
    }
