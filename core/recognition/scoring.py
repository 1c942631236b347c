"""Length-fair window scores and the per-recording tables they are read from.

log p(X[s:e] | theta) adds one negative term per sample, so raw log-likelihoods favour the
shortest window. Two scores (``score``) put windows of any length on one scale:

- ``"background"`` (default): every hypothesis explains the *whole* recording, the window by
  the action's PHMM and every other sample by a background model g (one full Gaussian over all
  training frames of the task), so the score

      log p(X[s:e] | theta) - sum_{t in [s, e)} log g(x_t)      (+ sum_t log g(x_t), the same
                                                                   for every window)

  is the log-likelihood of one segmentation of the same T samples. A sample joins the window
  when the action explains it better than the background does, and not otherwise; this is the
  explicit-duration view of "background, action, background" with a flat duration prior.
  With ``competitors`` (the task's other actions' PHMMs), g is the equal-weight mixture of the
  broad Gaussian and every competitor state's Gaussian at this recording's theta: samples
  outside the window are then "some other action of the task (or anything else)", so a window
  stops where a neighbouring action explains the samples better (e.g. a reach does not run on
  into the unscrewing that follows it just because its last state sits at the bottle too).
- ``"per_sample"``: log p(X[s:e] | theta) / (e - s). It is biased towards the core of the
  action: dropping the worst-fitting samples at the ends raises the mean (tests/recognition
  show it cutting planted actions short), which is why it is not the default.

For a left-right PHMM the window must also end in the last state (``final_state``), so a window
that stops half way through the action cannot score as well as one that completes it.

Speed. Windows are scored with the scaled left-right forward of
:mod:`core.recognition.scaled_forward` (S bidiagonal LAPACK solves over time, one column per
distinct start, no Python loop over time); a window that underflows there is scored in log
space when its upper bound says it could still win, and left out (NaN) when it provably cannot
(:meth:`Scorer.candidates`; :meth:`Scorer.above` for a climb's step). :class:`Band` holds one
scaled table of every window from a run of consecutive starts (the PHMM-only baseline), resolved
the same way; :func:`band_table` is its log-space counterpart.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidParameter
from core.recognition.action_models import ActionModel
from core.recognition.scaled_forward import (
    scaled_prefix_log_likelihoods,
    scaled_rectangle_log_likelihoods,
    scaled_window_log_likelihoods,
)
from core.recognition.window_likelihoods import prefix_log_likelihoods, window_log_likelihoods
from core.trajectory.phmm import is_bidiagonal

__all__ = ["SCORES", "Band", "Scorer", "band_table"]

SCORES = ("background", "per_sample")


@dataclass(frozen=True)
class Scorer:
    """Per-recording tables shared by every window: log emissions and the background's sums.

    Attributes:
        model: the action's models.
        log_emis: (T, S) log b_i(x_t) at theta.
        background_prefix: (T + 1,) cumulative sums of log g(x_t), from 0.
        score: one of :data:`SCORES`.
        background: (T,) log g(x_t).
        is_scaled: whether the scaled forward applies (:meth:`scaled`), decided once.
    """

    model: ActionModel
    log_emis: NDArray[np.float64]
    background_prefix: NDArray[np.float64]
    score: str
    background: NDArray[np.float64]
    is_scaled: bool

    @classmethod
    def build(
        cls, model: ActionModel, positions: NDArray[np.float64], theta: ArrayLike, score: str
    ) -> Scorer:
        """The tables of one recording (positions (T, D), theta (P,)) for one score.

        Raises:
            InvalidParameter: on a score not in :data:`SCORES`.
        """
        if score not in SCORES:
            raise InvalidParameter(f"score={score!r} is unknown; allowed: {SCORES}")
        log_emis = model.phmm.log_emissions(positions, theta)
        density = model.background_log_density(positions, theta)
        return cls._of(model, log_emis, density, score)

    @classmethod
    def _of(cls, model: ActionModel, log_emis: NDArray[np.float64],
            density: NDArray[np.float64], score: str) -> Scorer:
        prefix = np.concatenate([[0.0], np.cumsum(density)])
        scaled = is_bidiagonal(model.phmm.transmat) and bool(np.all(np.isfinite(log_emis)))
        return cls(model, log_emis, prefix, score, density, scaled)

    def part(self, lo: int, hi: int) -> Scorer:
        """The tables of the frames [lo, hi) alone, as :meth:`build` on them would make them.

        The same rows, read not recomputed; the background's sums restart at lo.
        """
        if (lo, hi) == (0, self.log_emis.shape[0]):
            return self
        return Scorer._of(self.model, self.log_emis[lo:hi], self.background[lo:hi], self.score)

    def log_likelihood(self, fair: float, start: int, end: int) -> float:
        """The PHMM log-likelihood [nats] of the window [start, end) scoring ``fair``.

        The inverse of :meth:`fair`: equal to the forward's value to round-off.
        """
        if self.score == "per_sample":
            return fair * (end - start)
        return fair + float(self.background_prefix[end] - self.background_prefix[start])

    def fair(self, loglik: NDArray, starts: NDArray, ends: NDArray) -> NDArray[np.float64]:
        """The length-fair score of windows with PHMM log-likelihoods ``loglik``."""
        if self.score == "per_sample":
            return loglik / (ends - starts)
        return loglik - (self.background_prefix[ends] - self.background_prefix[starts])

    def windows(self, starts: NDArray, ends: NDArray) -> NDArray[np.float64]:
        """The length-fair score of windows [starts, ends)."""
        ll = window_log_likelihoods(self.model.phmm, self.log_emis, starts, ends,
                                    self.model.final_state)
        return self.fair(ll, starts, ends)

    def scaled(self) -> bool:
        """Whether the scaled forward applies (left-right A, finite emissions)."""
        return self.is_scaled

    def candidates(self, starts: NDArray, ends: NDArray, floor: float) -> NDArray[np.float64]:
        """Length-fair scores of windows, exact where they could exceed ``floor``.

        The scaled forward (:mod:`core.recognition.scaled_forward`) scores every window; one
        it cannot resolve is scored exactly (log space) when its upper bound reaches ``floor``
        or the best resolved score, whichever is lower, and is NaN otherwise: such a window is
        provably below both, so neither an argmax nor a "does any beat floor" test needs it.
        """
        return self._resolved(starts, ends, floor, min)

    def above(self, starts: NDArray, ends: NDArray, floor: float) -> NDArray[np.float64]:
        """Length-fair scores of windows, exact where one could be the best above ``floor``.

        A climb's step: only such a window is ever chosen. As :meth:`candidates`, but a
        window the scaled forward cannot resolve is scored exactly only when its upper bound
        reaches both ``floor`` and the best resolved score: one left NaN is provably below one
        of them, so it is neither the argmax nor above ``floor`` unless a resolved window is
        both.
        """
        return self._resolved(starts, ends, floor, max)

    def rectangle(self, first: int, last: int, end_lo: int, end_hi: int,
                  floor: float) -> NDArray[np.float64]:
        """Length-fair scores of the windows first <= s <= last, end_lo <= e <= end_hi, (R, E).

        One scaled pass over the R starts (:func:`scaled_rectangle_log_likelihoods`); -inf
        where the window is not allowed (its length outside [min_length, max_length]); exact
        where one could be the best above ``floor``, NaN elsewhere (as :meth:`above`).
        Needs :meth:`scaled`.
        """
        m = self.model
        ll, bound = scaled_rectangle_log_likelihoods(m.phmm, self.log_emis, first, last,
                                                     end_lo, end_hi, m.final_state)
        starts = np.arange(first, last + 1)[:, None]
        ends = np.arange(end_lo, end_hi + 1)[None]
        length = ends - starts
        allowed = (length >= m.min_length) & (length <= m.max_length)
        fair = np.where(allowed, self.fair(ll, starts, np.maximum(ends, starts)), -np.inf)
        upper = np.where(allowed, self.fair(bound, starts, np.maximum(ends, starts)), -np.inf)
        resolved = ~np.isnan(fair)
        best = float(fair[resolved].max()) if resolved.any() else -np.inf
        r, c = np.nonzero(~resolved & (upper >= max(floor, best)))
        if r.size:
            fair[r, c] = self.windows(r + first, c + end_lo)
        return fair

    def scaled_scores(self, starts: NDArray, ends: NDArray
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Length-fair scores of K windows by the scaled forward alone.

        Returns:
            (K,) scores, NaN where the scaled forward cannot resolve a window, and (K,) upper
            bounds (the score where resolved).
        """
        m = self.model
        ll, bound = scaled_window_log_likelihoods(m.phmm, self.log_emis, starts, ends,
                                                  m.final_state)
        return self.fair(ll, starts, ends), self.fair(bound, starts, ends)

    def _resolved(self, starts: NDArray, ends: NDArray, floor: float,
                  pick: Callable[[float, float], float]) -> NDArray[np.float64]:
        if not self.scaled():
            return self.windows(starts, ends)
        fair, upper = self.scaled_scores(starts, ends)
        resolved = ~np.isnan(fair)
        best = float(fair[resolved].max()) if resolved.any() else -np.inf
        need = ~resolved & (upper >= pick(floor, best))
        if need.any():
            fair[need] = self.windows(starts[need], ends[need])
        return fair


class Band:
    """Length-fair scores of every window from the starts first..last, resolved on demand.

    The scaled forward (:func:`scaled_prefix_log_likelihoods`) fills the table once; the
    windows it cannot resolve (NaN) and that could exceed a caller's floor are scored exactly
    in log space, all in one batched call (:meth:`resolve_above`), and stored. The PHMM-only
    baseline's table.
    """

    def __init__(self, scorer: Scorer, first: int, last: int) -> None:
        m = scorer.model
        self.scorer, self.first, self.last = scorer, first, last
        ll, bound = scaled_prefix_log_likelihoods(m.phmm, scorer.log_emis, first, last,
                                                  m.max_length, m.final_state)
        starts = np.arange(first, last + 1)[:, None]
        ends = np.minimum(starts + np.arange(1, m.max_length + 1)[None], len(scorer.log_emis))
        self.fair = scorer.fair(ll, starts, ends)
        self.upper = scorer.fair(bound, starts, ends)
        self.fair[:, : m.min_length - 1] = -np.inf
        self.upper[:, : m.min_length - 1] = -np.inf

    def resolve_above(self, floor: float) -> None:
        """Score exactly every unresolved window whose upper bound exceeds ``floor``.

        One batched log-space call; afterwards a NaN entry provably scores <= floor.
        """
        r, c = np.nonzero(np.isnan(self.fair) & (self.upper > floor))
        if r.size:
            starts = r + self.first
            self.fair[r, c] = self.scorer.windows(starts, starts + c + 1)

    def best(self) -> tuple[int, int, float]:
        """The best window of the band (ties: the earlier start, then the earlier end)."""
        resolved = ~np.isnan(self.fair)
        self.resolve_above(float(self.fair[resolved].max()) if resolved.any() else -np.inf)
        k = int(np.nanargmax(np.where(np.isnan(self.fair), -np.inf, self.fair)))
        r0, c0 = divmod(k, self.fair.shape[1])
        return r0 + self.first, r0 + self.first + c0 + 1, float(self.fair[r0, c0])


def band_table(scorer: Scorer, lo: int, hi: int) -> NDArray[np.float64]:
    """Length-fair scores of every window starting in [lo, hi], (hi - lo + 1, max_length)."""
    m = scorer.model
    starts = np.arange(lo, hi + 1, dtype=np.int64)
    ll = prefix_log_likelihoods(m.phmm, scorer.log_emis, starts, m.max_length, m.final_state)
    ends = np.minimum(starts[:, None] + np.arange(1, m.max_length + 1)[None], len(scorer.log_emis))
    fair = scorer.fair(ll, starts[:, None], ends)
    fair[:, : m.min_length - 1] = -np.inf
    return fair

