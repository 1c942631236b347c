"""Hierarchical extraction of a known action from a long recording (thesis 4.1.4, Fig. 18).

For a recording of T samples (events E (T,) and hand positions X (T, D) on one clock, the
object's position theta (P,)) and one action's models:

1. the action's PSM scores every window [s, e) with min_length <= e - s <= max_length
   (:func:`core.semantic.subsequence.score_subsequences`, Eq. (15));
2. the ``n_hypotheses`` (30 in the thesis) best windows go to the action's PHMM;
3. the window with the best PHMM score is the extracted action.

Length-fair score. log p(X[s:e] | theta) adds one negative term per sample, so raw
log-likelihoods favour the shortest window. Two scores put windows of any length on one scale:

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

Hypotheses (``selection``). ``"top"`` passes the 30 best windows by PSM score, as the thesis
does; they come in tied runs (a PSM cannot tell windows apart whose events fall into the same
bins, Fig. 19), so the 30 often sit on one spot. ``"distinct"`` (default, an addition) passes
the 30 best that overlap no better window by more than IoU ``max_overlap`` = 0.5 (greedy
non-maximum suppression, as in object detection), so they cover 30 different places.

Refinement (``refine``, an addition to the thesis). A PSM cannot tell windows apart whose
events fall into the same bins, so its best windows come in tied runs (Fig. 19), and the 30
best may all sit a few samples off the action. After the PHMM picks the best hypothesis
[s, e), it also scores every window whose start and end lie within one PSM bin, ceil((e - s) /
N_s) samples, of s and e (the PSM's resolution), moves to the best, and repeats until no
neighbour scores higher (a hill-climb; the score only rises, so it stops). Each step scores only
that neighbourhood, (2w + 1)^2 windows from 2w + 1 starts.

Exactness. The batched forward pass is exact in log space (a left-right A has two terms per
state, combined by logaddexp; a general A by a log-sum-exp over predecessors), so the last
state's log alpha stays finite however far below the best state it falls.

Speed. The PHMM's log emission matrix log b_i(x_t) (T, S) is computed once per recording and
action (theta is known). The hierarchical method scores its hypotheses with the scaled
left-right forward of :mod:`core.recognition.scaled_forward` (S bidiagonal LAPACK solves over
time, one column per distinct start, no Python loop over time); a window that underflows there
is scored in log space when its upper bound says it could still win, and left out (NaN in
``hypothesis_scores``) when it provably cannot (:meth:`_Scorer.candidates`). The refinement
reads its neighbourhoods from one scaled table of every window starting within three bins of
the current start (:class:`_Band`), resolved the same way. :func:`fast_window_log_likelihoods`
is the same fast path with every window exact. The log-space reference, one batched forward
pass per distinct window start reading slices of the emission matrix (every window starting at
s is a prefix of the pass from s, :func:`prefix_log_likelihoods`), is what the fast paths are
tested against.

The PHMM-only baseline computes what the hierarchical method computes for each hypothesis (the
same known theta, emission matrix, length-fair score and end condition), for every window of
allowed length, with the same fast kernel: one scaled table over all starts (:class:`_Band`,
every window from s a prefix of the pass from s), exact wherever a window could win;
:func:`_phmm_only_reference` is its log-space reference. Neither method estimates theta per
window: the object position is known per recording. So the two differ only in which windows
the PHMM sees. With prefixes shared, the PHMM costs O(S) per (start, length) cell, the same
order as the PSM's O(N_s) per window, so the semantic filter can save at most a constant
factor here; against a PHMM that scores each window on its own (O(L S) per window, as the
thesis's evaluation does), it saves a factor of about L.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.recognition.scaled_forward import (
    scaled_prefix_log_likelihoods,
    scaled_window_log_likelihoods,
)
from core.semantic.events import check_events, min_sequence_length
from core.semantic.psm import PSM, train_psm
from core.semantic.subsequence import SubsequenceScores, score_subsequences
from core.trajectory.phmm import (
    PHMM,
    gaussian_log_emissions,
    is_bidiagonal,
    logsumexp,
    train_phmm,
)

__all__ = [
    "N_HYPOTHESES",
    "SCORES",
    "SELECTIONS",
    "KERNELS",
    "MAX_OVERLAP",
    "Background",
    "select_hypotheses",
    "ActionModel",
    "Extraction",
    "train_action_model",
    "prefix_log_likelihoods",
    "window_log_likelihoods",
    "fast_window_log_likelihoods",
    "all_window_log_likelihoods",
    "extract_action",
    "extract_psm_only",
    "extract_phmm_only",
]

N_HYPOTHESES = 30
SCORES = ("background", "per_sample")
SELECTIONS = ("distinct", "top")
KERNELS = ("scaled", "log")
MAX_OVERLAP = 0.5


@dataclass(frozen=True)
class Background:
    """The background model g: one Gaussian over all training frames of a task.

    Attributes:
        mean: (D,) [m].
        covar: (D, D) [m^2], positive definite.
    """

    mean: NDArray[np.float64]
    covar: NDArray[np.float64]

    @classmethod
    def fit(cls, frames: ArrayLike, covar_reg: float = 1e-5) -> Background:
        """Mean and covariance (+ covar_reg I) of (N, D) frames, N >= 2.

        Raises:
            InvalidData: with fewer than two frames or NaN.
        """
        x = np.asarray(frames, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] < 2 or not np.all(np.isfinite(x)):
            raise InvalidData(f"background frames must be finite (N >= 2, D), got {x.shape}")
        cov = np.cov(x, rowvar=False).reshape(x.shape[1], x.shape[1])
        return cls(x.mean(axis=0), cov + covar_reg * np.eye(x.shape[1]))

    def log_density(self, X: ArrayLike) -> NDArray[np.float64]:  # noqa: N803
        """Per-frame log g(x_t), (T,)."""
        x = np.asarray(X, dtype=np.float64)
        return gaussian_log_emissions(x, self.mean[None], self.covar[None])[:, 0]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict."""
        return {"mean": self.mean.tolist(), "covar": self.covar.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Background:
        """Inverse of :meth:`to_dict`."""
        return cls(np.asarray(data["mean"], dtype=np.float64),
                   np.asarray(data["covar"], dtype=np.float64))


@dataclass(frozen=True)
class ActionModel:
    """The two models of one action and the window lengths searched.

    Attributes:
        name: the action.
        psm: its semantic model (events).
        phmm: its trajectory model (positions, theta = the object position).
        min_length: shortest window searched [samples].
        max_length: longest window searched [samples].
        background: the model g of samples outside the action (``"background"`` score).
        final_state: a left-right window must end in the PHMM's last state.
        competitors: PHMMs of the task's other actions, mixed into g (module docstring).
    """

    name: str
    psm: PSM
    phmm: PHMM
    min_length: int
    max_length: int
    background: Background
    final_state: bool = True
    competitors: tuple[PHMM, ...] = ()

    def __post_init__(self) -> None:
        low = min_sequence_length(self.psm.n_states)
        if not low <= self.min_length <= self.max_length:
            raise InvalidParameter(
                f"need max(2, N_s) = {low} <= min_length = {self.min_length} <= "
                f"max_length = {self.max_length}"
            )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict."""
        return {"name": self.name, "psm": self.psm.to_dict(), "phmm": self.phmm.to_dict(),
                "min_length": self.min_length, "max_length": self.max_length,
                "background": self.background.to_dict(), "final_state": self.final_state,
                "competitors": [c.to_dict() for c in self.competitors]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ActionModel:
        """Inverse of :meth:`to_dict`."""
        return cls(str(data["name"]), PSM.from_dict(data["psm"]), PHMM.from_dict(data["phmm"]),
                   int(data["min_length"]), int(data["max_length"]),
                   Background.from_dict(data["background"]), bool(data["final_state"]),
                   tuple(PHMM.from_dict(c) for c in data.get("competitors", [])))

    def background_log_density(self, X: NDArray, theta: ArrayLike) -> NDArray[np.float64]:  # noqa: N803
        """Per-frame log g(x_t), (T,): the broad Gaussian mixed with the competitors' states.

        One batched emission call for the broad Gaussian and every competitor state.
        """
        others = self.competitors
        means = np.concatenate([self.background.mean[None]] + [c.means(theta) for c in others])
        covars = np.concatenate([self.background.covar[None]] + [c.covars for c in others])
        table = gaussian_log_emissions(np.asarray(X, dtype=np.float64), means, covars)
        return logsumexp(table, axis=1) - np.log(table.shape[1])


@dataclass(frozen=True)
class Extraction:
    """One action extracted from one recording.

    Attributes:
        action: the action's name.
        start: first sample of the extracted window.
        end: one past its last sample (half-open).
        score: the winner's length-fair PHMM score [nats / sample], or its PSM L* [nats] for
            the PSM-only baseline.
        hypotheses: the windows the PSM passed on, best first (empty for PHMM-only).
        hypothesis_scores: (K,) the PHMM score of each hypothesis [nats / sample]; NaN for a
            hypothesis the scaled forward could not resolve and that provably scores below
            the winner (:meth:`_Scorer.candidates`).
    """

    action: str
    start: int
    end: int
    score: float
    hypotheses: SubsequenceScores
    hypothesis_scores: NDArray[np.float64]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict (hypotheses as [start, end, psm score, phmm score or None] rows)."""
        rows = [
            [int(s), int(e), float(v), None if np.isnan(p) else float(p)]
            for s, e, v, p in zip(self.hypotheses.starts, self.hypotheses.ends,
                                  self.hypotheses.scores, self.hypothesis_scores, strict=True)
        ]
        return {"action": self.action, "start": self.start, "end": self.end,
                "score": float(self.score), "hypotheses": rows}


def _length_bounds(lengths: Sequence[int], n_states: int, margin: float) -> tuple[int, int]:
    low = min_sequence_length(n_states)
    lo = max(low, int(np.floor(min(lengths) * (1.0 - margin))))
    hi = max(lo, int(np.ceil(max(lengths) * (1.0 + margin))))
    return lo, hi


def train_action_model(
    name: str,
    events: Sequence[ArrayLike],
    positions: Sequence[ArrayLike],
    thetas: ArrayLike,
    background: Background,
    n_psm_states: int = 10,
    n_phmm_states: int = 8,
    length_margin: float = 0.25,
    **phmm_options: Any,
) -> ActionModel:
    """Train an action's PSM and PHMM from its labelled training segments.

    Args:
        name: the action.
        events: N segments of events (T_n,).
        positions: the same N segments of hand positions (T_n, D), on the events' clock.
        thetas: (N, P) object position of each segment's recording.
        background: the task's background model (:meth:`Background.fit` on training frames).
        n_psm_states: N_s of the PSM.
        n_phmm_states: S of the left-right PHMM.
        length_margin: searched lengths are [(1 - m) min T_n, (1 + m) max T_n].
        **phmm_options: passed to :func:`core.trajectory.phmm.train_phmm` (n_iter, tol,
            covar_reg, w_ridge, topology).

    Raises:
        ShapeMismatch: if events and positions differ in count or length.
    """
    if len(events) != len(positions):
        raise ShapeMismatch(f"{len(events)} event segments but {len(positions)} position segments")
    lengths = [int(np.shape(e)[0]) for e in events]
    if lengths != [int(np.shape(x)[0]) for x in positions]:
        raise ShapeMismatch("each event segment must be as long as its position segment")
    if not 0.0 <= length_margin < 1.0:
        raise InvalidParameter(f"length_margin must lie in [0, 1), got {length_margin!r}")
    psm = train_psm(list(events), n_psm_states)
    phmm = train_phmm(list(positions), thetas, n_phmm_states, **phmm_options).model
    lo, hi = _length_bounds(lengths, n_psm_states, length_margin)
    return ActionModel(name, psm, phmm, lo, hi, background, phmm.topology == "left-right")


def _log(p: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(divide="ignore"):
        return np.log(p)


def prefix_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    starts: ArrayLike,
    max_length: int,
    final_state: bool = False,
) -> NDArray[np.float64]:
    """The log-likelihoods log p(X[s : s + l + 1]), all starts s and l < max_length, batched.

    Args:
        phmm: the model (pi, A are used; emissions come in ``log_emis``).
        log_emis: (T, S) log b_i(x_t) of the whole recording.
        starts: (R,) window starts.
        max_length: longest prefix [samples].
        final_state: take only paths ending in the last state (left-right end condition).

    Returns:
        (R, max_length); entries with s + l >= T are -inf.
    """
    s = np.asarray(starts, dtype=np.int64)
    every_step = np.broadcast_to(np.arange(s.shape[0]), (max_length, s.shape[0]))
    out = _forward_rows(phmm, log_emis, s, list(every_step), final_state)
    out[s[:, None] + np.arange(max_length)[None] >= log_emis.shape[0]] = -np.inf
    return out


def _forward_rows(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    starts: NDArray[np.int64],
    record: list[NDArray[np.int64]],
    final_state: bool,
) -> NDArray[np.float64]:
    """Batched forward passes from ``starts``; at step l, log p of rows ``record[l]`` is kept.

    Returns:
        (R, len(record)) with the recorded entries filled, -inf elsewhere.
    """
    n = log_emis.shape[0]
    out = np.full((starts.shape[0], len(record)), -np.inf)
    log_trans = _log(phmm.transmat)
    bidiagonal = is_bidiagonal(phmm.transmat)
    stay, move = np.diag(log_trans)[None], np.diag(log_trans, 1)[None]
    index = np.minimum(starts[None] + np.arange(len(record))[:, None], n - 1)  # (L, R)
    emis = log_emis[index]  # (L, R, S), gathered once
    alpha = _log(phmm.startprob)[None] + emis[0]
    new, moved = np.empty_like(alpha), np.empty_like(alpha[:, 1:])
    for step, rows in enumerate(record):
        if step > 0 and bidiagonal:
            np.add(alpha, stay, out=new)
            np.add(alpha[:, :-1], move, out=moved)
            np.logaddexp(new[:, 1:], moved, out=new[:, 1:])
            new += emis[step]
            alpha, new = new, alpha
        elif step > 0:
            alpha = _general_step(alpha, log_trans) + emis[step]
        if rows.size:
            a = alpha[rows]
            out[rows, step] = a[:, -1] if final_state else _row_logsumexp(a)
    return out


def _general_step(alpha: NDArray, log_trans: NDArray) -> NDArray[np.float64]:
    """Exact log-space transition: logsumexp_i (alpha_i + log A_ij) for every j."""
    a = alpha[:, :, None] + log_trans[None]
    m = np.max(a, axis=1, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.log(np.exp(a - m).sum(axis=1)) + m[:, 0]


def _row_logsumexp(a: NDArray[np.float64]) -> NDArray[np.float64]:
    m = np.max(a, axis=1, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.log(np.exp(a - m).sum(axis=1)) + m[:, 0]


def _check_windows(
    starts: ArrayLike, ends: ArrayLike, n: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    s = np.asarray(starts, dtype=np.int64)
    e = np.asarray(ends, dtype=np.int64)
    if s.shape != e.shape or s.ndim != 1:
        raise ShapeMismatch(f"starts {s.shape} and ends {e.shape} must be equal (K,) arrays")
    if s.size and (s.min() < 0 or np.any(e <= s) or e.max() > n):
        raise InvalidData(f"windows must satisfy 0 <= start < end <= T = {n}")
    return s, e


def window_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    starts: ArrayLike,
    ends: ArrayLike,
    final_state: bool = False,
) -> NDArray[np.float64]:
    """The log-likelihoods log p(X[s:e]) of K windows from one pass per distinct start, (K,).

    Raises:
        InvalidData: if a window is empty or leaves [0, T).
    """
    s, e = _check_windows(starts, ends, log_emis.shape[0])
    if s.size == 0:
        return np.zeros(0)
    unique, row = np.unique(s, return_inverse=True)
    lengths = e - s
    key = np.unique((lengths - 1) * unique.size + row)  # (step, start row), sorted
    cuts = np.searchsorted(key, np.arange(1, int(lengths.max())) * unique.size)
    record = np.split(key % unique.size, cuts)  # rows whose window ends at each step
    table = _forward_rows(phmm, log_emis, unique, record, final_state)
    return table[row, lengths - 1]


def fast_window_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    starts: ArrayLike,
    ends: ArrayLike,
    final_state: bool = False,
) -> NDArray[np.float64]:
    """:func:`window_log_likelihoods` by the scaled bidiagonal solves, equal to round-off.

    A left-right A goes through :func:`core.recognition.scaled_forward
    .scaled_window_log_likelihoods`; the windows it cannot resolve (underflow), and every
    window of a general A, go through :func:`window_log_likelihoods`.

    Raises:
        InvalidData: if a window is empty or leaves [0, T).
    """
    s, e = _check_windows(starts, ends, log_emis.shape[0])
    if s.size == 0 or not is_bidiagonal(phmm.transmat) or not np.all(np.isfinite(log_emis)):
        return window_log_likelihoods(phmm, log_emis, s, e, final_state)
    out, _ = scaled_window_log_likelihoods(phmm, log_emis, s, e, final_state)
    missing = np.isnan(out)
    if missing.any():
        out[missing] = window_log_likelihoods(phmm, log_emis, s[missing], e[missing], final_state)
    return out


def all_window_log_likelihoods(
    phmm: PHMM,
    log_emis: NDArray[np.float64],
    min_length: int,
    max_length: int,
    final_state: bool = False,
) -> SubsequenceScores:
    """The log-likelihood log p(X[s:e]) of every window of allowed length (PHMM-only)."""
    n = log_emis.shape[0]
    if n < min_length:
        raise InvalidData(f"the recording has {n} samples, fewer than min_length={min_length}")
    starts = np.arange(n - min_length + 1, dtype=np.int64)
    table = prefix_log_likelihoods(phmm, log_emis, starts, max_length, final_state)
    lengths = np.arange(min_length, max_length + 1)
    ss, ll = np.meshgrid(starts, lengths, indexing="ij")
    keep = ss + ll <= n
    scores = table[:, min_length - 1 :][keep]
    return SubsequenceScores(ss[keep], ss[keep] + ll[keep], scores)


def _check_recording(
    events: ArrayLike, positions: ArrayLike, phmm: PHMM
) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    e = check_events(events)
    x = np.asarray(positions, dtype=np.float64)
    if x.shape != (e.shape[0], phmm.n_dims):
        raise ShapeMismatch(
            f"positions must have shape ({e.shape[0]}, {phmm.n_dims}) to match the events, "
            f"got {x.shape}"
        )
    return e, x


@dataclass(frozen=True)
class _Scorer:
    """Per-recording tables shared by every window: log emissions and the background's sums."""

    model: ActionModel
    log_emis: NDArray[np.float64]
    background_prefix: NDArray[np.float64]
    score: str

    @classmethod
    def build(
        cls, model: ActionModel, positions: NDArray[np.float64], theta: ArrayLike, score: str
    ) -> _Scorer:
        if score not in SCORES:
            raise InvalidParameter(f"score={score!r} is unknown; allowed: {SCORES}")
        log_emis = model.phmm.log_emissions(positions, theta)
        density = model.background_log_density(positions, theta)
        prefix = np.concatenate([[0.0], np.cumsum(density)])
        return cls(model, log_emis, prefix, score)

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
        return is_bidiagonal(self.model.phmm.transmat) and bool(np.all(np.isfinite(self.log_emis)))

    def candidates(self, starts: NDArray, ends: NDArray, floor: float) -> NDArray[np.float64]:
        """Length-fair scores of windows, exact where they could exceed ``floor``.

        The scaled forward (:mod:`core.recognition.scaled_forward`) scores every window; one
        it cannot resolve is scored exactly (log space) when its upper bound reaches ``floor``
        or the best resolved score, whichever is lower, and is NaN otherwise: such a window is
        provably below both, so neither an argmax nor a "does any beat floor" test needs it.
        """
        m = self.model
        if not self.scaled():
            return self.windows(starts, ends)
        ll, bound = scaled_window_log_likelihoods(m.phmm, self.log_emis, starts, ends,
                                                  m.final_state)
        fair, upper = self.fair(ll, starts, ends), self.fair(bound, starts, ends)
        resolved = ~np.isnan(fair)
        level = min(floor, float(fair[resolved].max())) if resolved.any() else -np.inf
        need = ~resolved & (upper >= level)
        if need.any():
            fair[need] = self.windows(starts[need], ends[need])
        return fair


class _Band:
    """Length-fair scores of every window from the starts first..last, resolved on demand.

    The scaled forward (:func:`scaled_prefix_log_likelihoods`) fills the table once; the
    windows it cannot resolve (NaN) and that could exceed a caller's floor are scored exactly
    in log space, all in one batched call (:meth:`resolve_above`), and stored. A private cache
    of the refinement and the PHMM-only baseline.
    """

    def __init__(self, scorer: _Scorer, first: int, last: int) -> None:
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

    def covers(self, first: int, last: int) -> bool:
        """Whether every start in [first, last] is in the band."""
        return self.first <= first and last <= self.last

    def resolve_above(self, floor: float) -> None:
        """Score exactly every unresolved window whose upper bound exceeds ``floor``.

        One batched log-space call; afterwards a NaN entry provably scores <= floor.
        """
        r, c = np.nonzero(np.isnan(self.fair) & (self.upper > floor))
        if r.size:
            starts = r + self.first
            self.fair[r, c] = self.scorer.windows(starts, starts + c + 1)

    def scores(self, starts: NDArray, ends: NDArray) -> NDArray[np.float64]:
        """Length-fair scores of windows in the band (NaN: at most the last resolve floor)."""
        return self.fair[starts - self.first, ends - starts - 1]

    def best(self) -> tuple[int, int, float]:
        """The best window of the band (ties: the earlier start, then the earlier end)."""
        resolved = ~np.isnan(self.fair)
        self.resolve_above(float(self.fair[resolved].max()) if resolved.any() else -np.inf)
        k = int(np.nanargmax(np.where(np.isnan(self.fair), -np.inf, self.fair)))
        r0, c0 = divmod(k, self.fair.shape[1])
        return r0 + self.first, r0 + self.first + c0 + 1, float(self.fair[r0, c0])

def select_hypotheses(
    scores: SubsequenceScores, k: int, selection: str = "distinct", max_overlap: float = MAX_OVERLAP
) -> SubsequenceScores:
    """The k windows passed to the PHMM, best first (module docstring, "Hypotheses").

    Args:
        scores: every window with its PSM score.
        k: how many.
        selection: ``"top"`` (the k best) or ``"distinct"`` (greedy non-maximum suppression).
        max_overlap: the largest IoU a ``"distinct"`` window may have with a better one.

    Raises:
        InvalidParameter: on an unknown selection or max_overlap outside [0, 1).
    """
    if selection not in SELECTIONS:
        raise InvalidParameter(f"selection={selection!r} is unknown; allowed: {SELECTIONS}")
    if not 0.0 <= max_overlap < 1.0:
        raise InvalidParameter(f"max_overlap must lie in [0, 1), got {max_overlap!r}")
    if selection == "top":
        return scores.top(k)
    ranked = scores.take(scores.order())
    return ranked.take(_suppress(ranked, k, max_overlap))


def _suppress(ranked: SubsequenceScores, k: int, max_overlap: float) -> NDArray[np.int64]:
    """Greedy NMS of windows in rank order, at most k indices (tested against the plain loop).

    Each kept window drops the later ones it overlaps (itself included: IoU 1), and only the
    survivors, carried as compact int32 arrays, are tested against the next, so the work
    shrinks as windows are suppressed.
    """
    small = np.int32 if len(ranked) < 2**31 and ranked.ends.max(initial=0) < 2**31 else np.int64
    idx = np.arange(len(ranked), dtype=small)
    starts, ends = ranked.starts.astype(small), ranked.ends.astype(small)
    chosen: list[int] = []
    while idx.size and len(chosen) < k:
        chosen.append(int(idx[0]))
        s, e = starts[0], ends[0]
        inter = np.minimum(ends, e)
        inter -= np.maximum(starts, s)  # < 0: apart, the test holds
        union = np.maximum(ends, e)
        union -= np.minimum(starts, s)
        keep = inter / union <= max_overlap
        idx, starts, ends = idx[keep], starts[keep], ends[keep]
    return np.array(chosen, dtype=np.int64)


def _check_hypotheses(n_hypotheses: int) -> None:
    if isinstance(n_hypotheses, bool) or not isinstance(n_hypotheses, int) or n_hypotheses < 1:
        raise InvalidParameter(f"n_hypotheses must be an integer >= 1, got {n_hypotheses!r}")


def _band_table(scorer: _Scorer, lo: int, hi: int) -> NDArray[np.float64]:
    """Length-fair scores of every window starting in [lo, hi], (hi - lo + 1, max_length)."""
    m = scorer.model
    starts = np.arange(lo, hi + 1, dtype=np.int64)
    ll = prefix_log_likelihoods(m.phmm, scorer.log_emis, starts, m.max_length, m.final_state)
    ends = np.minimum(starts[:, None] + np.arange(1, m.max_length + 1)[None], len(scorer.log_emis))
    fair = scorer.fair(ll, starts[:, None], ends)
    fair[:, : m.min_length - 1] = -np.inf
    return fair


def _neighbours(
    scorer: _Scorer, start: int, end: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every allowed window whose start and end lie within one PSM bin of [start, end)."""
    m, n = scorer.model, len(scorer.log_emis)
    w = -(-(end - start) // m.psm.n_states)
    ss, ee = np.meshgrid(np.arange(max(0, start - w), min(n - m.min_length, start + w) + 1),
                         np.arange(end - w, end + w + 1), indexing="ij")
    length = ee - ss
    ok = (length >= m.min_length) & (length <= m.max_length) & (ee <= n)
    return ss[ok], ee[ok]


def _refine(scorer: _Scorer, start: int, end: int, value: float) -> tuple[int, int, float]:
    """Hill-climb over one-PSM-bin neighbourhoods (module docstring, "Refinement").

    The scores of every window starting within three bins of the current start come from one
    scaled pass (:class:`_Band`), made exact, in one log-space call, for every window of the
    band that could beat the current one (the value only rises, so that stays true while the
    climb is in the band); the band is recomputed only when the climb leaves it. Each step
    moves to the best of the (2w + 1)^2 neighbours (ties: the earlier start, then the earlier
    end).
    :func:`_refine_reference` is the plain log-space version it is tested against.
    """
    if not scorer.scaled():
        return _refine_reference(scorer, start, end, value)
    m, n = scorer.model, len(scorer.log_emis)
    band: _Band | None = None
    while True:
        w = -(-(end - start) // m.psm.n_states)
        if band is None or not band.covers(max(0, start - w), min(n - m.min_length, start + w)):
            band = _Band(scorer, max(0, start - 3 * w),
                         max(0, min(n - m.min_length, start + 3 * w)))
            band.resolve_above(value)  # the climb only rises: NaN entries can never be chosen
        ss, ee = _neighbours(scorer, start, end)
        near = band.scores(ss, ee)
        near = np.where(np.isnan(near), -np.inf, near)
        k = int(np.argmax(near))
        if not near[k] > value:
            return start, end, value
        start, end, value = int(ss[k]), int(ee[k]), float(near[k])


def _refine_reference(
    scorer: _Scorer, start: int, end: int, value: float
) -> tuple[int, int, float]:
    """The slow reference of :func:`_refine`: log-space batched passes.

    The scores of all windows starting within three bins of the current start come from one
    batched pass (:func:`_band_table`); the band is recomputed only when the climb leaves it.
    """
    m, n = scorer.model, len(scorer.log_emis)
    lo = hi = -1
    table = np.zeros((0, 0))
    while True:
        w = -(-(end - start) // m.psm.n_states)
        if start - w < lo or start + w > hi:
            lo, hi = max(0, start - 3 * w), max(0, min(n - m.min_length, start + 3 * w))
            table = _band_table(scorer, lo, hi)
        ss, ee = np.meshgrid(np.arange(max(lo, start - w), min(hi, start + w) + 1),
                             np.arange(end - w, end + w + 1), indexing="ij")
        length = ee - ss
        ok = (length >= m.min_length) & (length <= m.max_length) & (ee <= n)
        near = np.where(ok, table[ss - lo, np.clip(length - 1, 0, m.max_length - 1)], -np.inf)
        k = np.unravel_index(int(np.argmax(near)), near.shape)
        if not near[k] > value:
            return start, end, value
        start, end, value = int(ss[k]), int(ee[k]), float(near[k])


def extract_action(
    model: ActionModel,
    events: ArrayLike,
    positions: ArrayLike,
    theta: ArrayLike,
    n_hypotheses: int = N_HYPOTHESES,
    score: str = "background",
    selection: str = "distinct",
    refine: bool = True,
) -> Extraction:
    """PSM filter, then PHMM: the hierarchical extraction of one action (module docstring).

    Args:
        model: the action's models.
        events: (T,) E(t) of the recording.
        positions: (T, D) hand positions on the same clock [m].
        theta: (P,) the object position [m].
        n_hypotheses: how many of the PSM's best windows the PHMM scores.
        score: the length-fair score, one of :data:`SCORES`.
        selection: how the hypotheses are chosen, one of :data:`SELECTIONS`.
        refine: search the winner's one-bin neighbourhood with the PHMM too.

    Raises:
        InvalidParameter: on bad n_hypotheses or score; ShapeMismatch / InvalidData on bad
        inputs.
    """
    _check_hypotheses(n_hypotheses)
    e, x = _check_recording(events, positions, model.phmm)
    every = score_subsequences(model.psm, e, model.min_length, model.max_length)
    top = select_hypotheses(every, n_hypotheses, selection)
    scorer = _Scorer.build(model, x, theta, score)
    fair = scorer.candidates(top.starts, top.ends, np.inf)
    best = int(np.nanargmax(fair))
    start, end, value = int(top.starts[best]), int(top.ends[best]), float(fair[best])
    if refine:
        start, end, value = _refine(scorer, start, end, value)
    return Extraction(model.name, start, end, value, top, fair)


def extract_psm_only(model: ActionModel, events: ArrayLike) -> Extraction:
    """Baseline: the window with the best PSM score L* (ties: earlier start, then earlier end)."""
    e = check_events(events)
    top = score_subsequences(model.psm, e, model.min_length, model.max_length).top(1)
    return Extraction(model.name, int(top.starts[0]), int(top.ends[0]), float(top.scores[0]),
                      top, np.full(1, np.nan))


def extract_phmm_only(
    model: ActionModel,
    events: ArrayLike,
    positions: ArrayLike,
    theta: ArrayLike,
    score: str = "background",
    kernel: str = "scaled",
) -> Extraction:
    """Baseline: the best length-fair PHMM score over all windows (no semantic filter).

    Args:
        model: the action's models.
        events: (T,) E(t) of the recording (checked, not used).
        positions: (T, D) hand positions [m].
        theta: (P,) the object position [m].
        score: the length-fair score, one of :data:`SCORES`.
        kernel: ``"scaled"`` (default: the hierarchical method's kernel, one scaled table over
            all starts, exact where a window could win) or ``"log"`` (the log-space batched
            pass per start, :func:`all_window_log_likelihoods`); one of :data:`KERNELS`. Both
            return the same window (tested).

    Raises:
        InvalidParameter: on an unknown score or kernel; InvalidData: if no window fits or
        none has a finite likelihood; ShapeMismatch on bad inputs.
    """
    if kernel not in KERNELS:
        raise InvalidParameter(f"kernel={kernel!r} is unknown; allowed: {KERNELS}")
    _, x = _check_recording(events, positions, model.phmm)
    n = x.shape[0]
    if n < model.min_length:
        raise InvalidData(f"the recording has {n} samples, fewer than min_length="
                          f"{model.min_length}")
    scorer = _Scorer.build(model, x, theta, score)
    if kernel == "scaled" and scorer.scaled():
        start, end, value = _Band(scorer, 0, n - model.min_length).best()
    else:
        start, end, value = _phmm_only_reference(scorer)
    if not np.isfinite(value):
        raise InvalidData(f"no window of {model.name!r} has a finite PHMM likelihood")
    empty = SubsequenceScores(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    return Extraction(model.name, start, end, value, empty, np.zeros(0))


def _phmm_only_reference(scorer: _Scorer) -> tuple[int, int, float]:
    """The best window over all windows by the log-space forward (the slow reference)."""
    m = scorer.model
    every = all_window_log_likelihoods(m.phmm, scorer.log_emis, m.min_length, m.max_length,
                                       m.final_state)
    fair = scorer.fair(every.scores, every.starts, every.ends)
    best = int(np.argmax(fair))
    return int(every.starts[best]), int(every.ends[best]), float(fair[best])
