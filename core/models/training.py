"""Train a model of one action from its labelled segments (every kind of :data:`KINDS`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidData, InvalidParameter
from core.io import Recording, Segment, segment_samples
from core.models.frames import CLOCK, frame_positions, object_theta
from core.models.params import check_params
from core.recognition import Background
from core.semantic import train_psm
from core.semantic.psm import STATES_RULE, default_n_states
from core.trajectory import ALDMP, DMP
from core.trajectory.phmm import train_phmm

__all__ = ["Example", "TrainedModel", "train_model"]

MIN_PATH_SAMPLES = 4


@dataclass(frozen=True)
class Example:
    """One labelled segment of a recording: what a model learns from."""

    recording: Recording
    segment: Segment

    @property
    def where(self) -> str:
        """The segment named for messages: ``'pour' [20, 40) of 'milk-00'``."""
        s = self.segment
        return f"{s.action!r} [{s.start}, {s.end}) of {self.recording.id!r}"


@dataclass(frozen=True)
class TrainedModel:
    """A trained model.

    Attributes:
        kind: the model kind.
        body: its parameters as JSON (``{"psm": ...}``, ``{"dmp": ...}``, ...).
        summary: a few figures for listings.
        params: the training parameters used (defaults filled in).
    """

    kind: str
    body: dict[str, Any]
    summary: dict[str, Any]
    params: dict[str, Any]


def train_model(kind: str, examples: Sequence[Example], params: dict[str, Any]) -> TrainedModel:
    """Train a model of one action from its labelled segments.

    Args:
        kind: ``psm``, ``dmp``, ``aldmp`` or ``phmm``.
        examples: the action's segments with their recordings (at least one).
        params: training parameters (unknown names are refused; defaults fill the rest).

    Raises:
        InvalidParameter: a bad kind or parameter.
        InvalidData: a segment without the data the kind needs, or too short; the message
            names the recording and the segment.
    """
    p = check_params(kind, params)
    if not examples:
        raise InvalidData("no labelled segment to train from")
    return _TRAINERS[kind](list(examples), p)


def _events(ex: Example, n_states: int) -> NDArray[np.uint8]:
    if ex.recording.events is None:
        raise InvalidData(f"recording {ex.recording.id!r} has no events: a PSM needs events "
                          f"(segment {ex.where})")
    events = ex.recording.events[ex.segment.start:ex.segment.end]
    need = max(2, n_states)
    if len(events) < need:
        raise InvalidData(f"segment {ex.where} has {len(events)} event samples; a PSM of "
                          f"{n_states} states needs at least {need}: lengthen it, or leave "
                          f"recording {ex.recording.id!r} out")
    return events


def _path(ex: Example) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    rec = ex.recording
    if rec.position is None or rec.t is None:
        raise InvalidData(f"recording {rec.id!r} has no trajectory: this model needs one")
    sl = segment_samples(rec, ex.segment)
    t, y = rec.t[sl], rec.position[sl]
    if len(t) < MIN_PATH_SAMPLES:
        raise InvalidData(f"segment {ex.where} has {len(t)} trajectory samples; at least "
                          f"{MIN_PATH_SAMPLES} are needed")
    return t - t[0], y


def _source(ex: Example) -> dict[str, Any]:
    return {"recording": ex.recording.id, "start": ex.segment.start, "end": ex.segment.end}


PHASE_RULE = ("phase unset: arc_length when every training segment's recording has a hand "
              "trajectory, else uniform")
"""The stated default of a PSM's phase (:class:`core.models.params.PsmParams`)."""


def _psm_phase(examples: list[Example], p: dict[str, Any]) -> tuple[str, str]:
    """The PSM's phase mapping and why: given, or by :data:`PHASE_RULE`.

    Raises:
        InvalidData: ``arc_length`` asked for segments whose recording has no trajectory.
    """
    bare = sorted({ex.recording.id for ex in examples
                   if ex.recording.position is None or ex.recording.t is None})
    if p["phase"] is None:
        return ("uniform" if bare else "arc_length"), PHASE_RULE
    if p["phase"] == "arc_length" and bare:
        raise InvalidData(f"phase='arc_length' needs the hand's path of every segment; "
                          f"recording(s) {bare} have no trajectory: leave them out or use "
                          "phase='uniform'")
    return p["phase"], "given"


def _psm_states(examples: list[Example], given: int | None, phase: str) -> tuple[int, str]:
    """N_s and why: given, or by :data:`core.semantic.psm.STATES_RULE`."""
    if given is not None:
        return given, "given"
    shortest = min(ex.segment.end - ex.segment.start for ex in examples)
    return default_n_states(phase, shortest), STATES_RULE


def _train_psm(examples: list[Example], p: dict[str, Any]) -> TrainedModel:
    """The PSM of the segments' events, phased by its mapping (:func:`_psm_phase`).

    The arc-length phase reads the hand path on the frame clock
    (:func:`core.models.frames.frame_positions`), where events and labels live. The stored
    params hold the phase and N_s used; the summary says how the phase was chosen.
    """
    phase, chosen = _psm_phase(examples, p)
    n_states, states_chosen = _psm_states(examples, p["n_states"], phase)
    p = {**p, "phase": phase, "n_states": n_states}
    events = [_events(ex, p["n_states"]) for ex in examples]
    paths = None
    if phase == "arc_length":
        paths = [_moving_path(ex) for ex in examples]
    psm = train_psm(events, p["n_states"], p["eps"], phase=phase, paths=paths)
    lengths = [len(e) for e in events]
    summary = {"n_examples": psm.n_examples, "p_event": psm.p_event.tolist(),
               "segment_lengths": [min(lengths), max(lengths)],
               "phase_chosen": chosen, "n_states_chosen": states_chosen}
    body = {"psm": psm.to_dict(), "lengths": lengths}
    return TrainedModel("psm", body, summary, p)


def _moving_path(ex: Example) -> NDArray[np.float64]:
    """The segment's hand path on the frame clock; refused if the hand never moves in it."""
    y = frame_positions(ex.recording, ex.segment.start, ex.segment.end)
    if not np.any(np.diff(y, axis=0)):
        raise InvalidData(f"the hand never moves in segment {ex.where}: it has no arc-length "
                          "phase; leave it out or use phase='uniform'")
    return y


def _pick(examples: list[Example], p: dict[str, Any]) -> Example:
    if not p["example"] < len(examples):
        raise InvalidParameter(f"example={p['example']} must index one of the "
                               f"{len(examples)} segments")
    return examples[p["example"]]


def _train_dmp(examples: list[Example], p: dict[str, Any]) -> TrainedModel:
    ex = _pick(examples, p)
    t, y = _path(ex)
    dmp = DMP.fit(t, y, n_basis=p["n_basis"])
    roll = dmp.rollout(dt=float(np.median(np.diff(t))), t_end=float(t[-1]))
    replay = np.stack([np.interp(t, roll.t, roll.position[0, :, d]) for d in range(y.shape[1])],
                      axis=1)
    rmse = float(np.sqrt(np.mean((replay - y) ** 2)))
    summary = {"duration_s": float(t[-1]), "dofs": int(y.shape[1]), "rmse_m": rmse,
               "source": _source(ex)}
    return TrainedModel("dmp", {"dmp": dmp.to_dict()}, summary, p)


def _train_aldmp(examples: list[Example], p: dict[str, Any]) -> TrainedModel:
    ex = _pick(examples, p)
    t, y = _path(ex)
    model = ALDMP.fit(t, y, n_basis=p["n_basis"])
    x = np.linspace(1.0, float(np.exp(-model.gains.alpha_x)), 100)
    speed = model.sigma_dot(x)
    summary = {"duration_s": float(t[-1]), "dofs": int(y.shape[1]),
               "speed_profile": {"x": x.tolist(), "sigma_dot": np.ravel(speed).tolist()},
               "source": _source(ex)}
    return TrainedModel("aldmp", {"aldmp": model.to_dict()}, summary, p)


def _train_phmm(examples: list[Example], p: dict[str, Any]) -> TrainedModel:
    """The PHMM of the segments' hand paths on the frame clock (:mod:`core.models.frames`).

    Its body also holds what extraction needs: the training lengths [frames], the thetas and
    the background g over the training recordings' frames (:class:`core.recognition.Background`).
    """
    seqs, thetas = [], []
    for ex in examples:
        seg = ex.segment
        y = frame_positions(ex.recording, seg.start, seg.end)
        if len(y) < MIN_PATH_SAMPLES:
            raise InvalidData(f"segment {ex.where} has {len(y)} frames; at least "
                              f"{MIN_PATH_SAMPLES} are needed")
        seqs.append(y)
        thetas.append(object_theta(ex.recording, ex.where))
    sizes = {len(th) for th in thetas}
    if len(sizes) != 1:
        raise InvalidData(f"the segments' object positions have different sizes {sorted(sizes)}")
    rng = np.random.default_rng(p["seed"]) if p["restarts"] else None
    fit = train_phmm(seqs, np.stack(thetas), n_states=p["n_states"], n_iter=p["n_iter"],
                     covar_reg=p["covar_reg"], restarts=p["restarts"], rng=rng)
    recordings = {ex.recording.id: ex.recording for ex in examples}
    frames = np.concatenate([frame_positions(r) for r in recordings.values()])
    background = Background.fit(frames, p["covar_reg"])
    summary = {"n_examples": len(seqs), "log_likelihood": float(fit.log_likelihood[-1]),
               "iterations": int(len(fit.log_likelihood) - 1), "converged": bool(fit.converged),
               "starts": list(fit.start_kinds), "best_start": fit.start_kinds[fit.best_start],
               "start_objectives": [None if np.isnan(v) else float(v)
                                    for v in fit.start_objectives]}
    body = {"phmm": fit.model.to_dict(), "clock": CLOCK, "lengths": [len(y) for y in seqs],
            "thetas": np.stack(thetas).tolist(), "background": background.to_dict()}
    return TrainedModel("phmm", body, summary, p)


_TRAINERS: dict[str, Callable[[list[Example], dict[str, Any]], TrainedModel]] = {
    "psm": _train_psm, "dmp": _train_dmp, "aldmp": _train_aldmp, "phmm": _train_phmm,
}
