"""Recognition's two budgets: windows for a uniform-phase PSM, window samples for an
arc-length one (which bins every sample of every window), each checked before any is scored."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.io import Recording
from core.models.recognition import recognize
from core.semantic import path_window_cells, train_psm, window_count

T, FPS, N_STATES, LO, HI = 200, 30.0, 10, 20, 40


def _recording() -> Recording:
    rng = np.random.default_rng(4)
    events = np.zeros(T, dtype=np.uint8)
    events[rng.choice(T, 12, replace=False)] = 1
    t = np.arange(T) / FPS
    position = np.cumsum(rng.uniform(0.001, 0.01, (T, 3)), axis=0)  # the hand always moves
    return Recording(id="budget-00", task="tea", source="uploaded", fps=FPS, frame_count=T,
                     t=t, position=position, events=events)


def _body(rec: Recording, phase: str) -> dict:
    assert rec.events is not None and rec.position is not None
    pieces = [rec.events[s:s + 30] for s in (0, 60, 120)]
    paths = [rec.position[s:s + 30] for s in (0, 60, 120)] if phase == "arc_length" else None
    psm = train_psm(pieces, N_STATES, phase=phase, paths=paths)
    return {"psm": psm.to_dict()}


@pytest.mark.parametrize("phase", ["uniform", "arc_length"])
def test_each_phase_is_held_to_its_own_budget(phase: str) -> None:
    rec = _recording()
    body = _body(rec, phase)
    windows, samples = window_count(T, LO, HI), path_window_cells(T, LO, HI)
    assert samples > windows  # the two budgets count different things
    own, other = (windows, samples) if phase == "uniform" else (samples, windows)
    budgets = {"uniform": "max_windows", "arc_length": "max_window_samples"}
    others = {"uniform": "max_window_samples", "arc_length": "max_windows"}
    # the other budget, however small, does not apply; the own one exactly at the count passes
    out = recognize("psm", body, rec, top=3, min_length=LO, max_length=HI,
                    **{budgets[phase]: own, others[phase]: 1})
    assert out["phase"] == phase and len(out["segments"]) == 3
    what = "windows" if phase == "uniform" else "window samples"
    with pytest.raises(InvalidParameter, match=f"{own} {what}"):
        recognize("psm", body, rec, min_length=LO, max_length=HI,
                  **{budgets[phase]: own - 1, others[phase]: 10 * other})
