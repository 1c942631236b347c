"""Recognition: extracting known actions from long recordings (thesis 4.1.4) and its metrics.

Modules: action_models (an action's PSM, PHMM, lengths and background), window_likelihoods (PHMM
log-likelihoods of many windows, log space), scaled_forward (the same by scaled bidiagonal
solves), scoring (length-fair scores), hypotheses (the PSM's windows passed on), refinement (the
one-bin hill-climb), extraction (the driver and the baselines), metrics.

Notation follows :mod:`core.trajectory.phmm` (S, D, P, theta) and :mod:`core.semantic.events`
(E, N_s); windows and segments are half-open sample ranges [start, end).
"""

from core.recognition.action_models import ActionModel, Background, train_action_model
from core.recognition.extraction import (
    KERNELS,
    REFINEMENTS,
    Extraction,
    extract_action,
    extract_phmm_only,
    extract_psm_only,
)
from core.recognition.hypotheses import (
    MAX_OVERLAP,
    N_HYPOTHESES,
    SELECTIONS,
    select_hypotheses,
    window_scores,
)
from core.recognition.metrics import (
    F1_THRESHOLDS,
    Segment,
    SegmentalScores,
    action_accuracy,
    check_segment,
    edit_score,
    extraction_accuracy,
    f1_at,
    recording_accuracy,
    segment_mask,
    segmental_scores,
    segments_from_frame_labels,
)
from core.recognition.scoring import SCORES
from core.recognition.window_likelihoods import (
    all_window_log_likelihoods,
    fast_window_log_likelihoods,
    prefix_log_likelihoods,
    window_log_likelihoods,
)

__all__ = [
    "KERNELS",
    "REFINEMENTS",
    # extraction
    "N_HYPOTHESES",
    "MAX_OVERLAP",
    "SCORES",
    "SELECTIONS",
    "ActionModel",
    "Background",
    "Extraction",
    "all_window_log_likelihoods",
    "extract_action",
    "extract_phmm_only",
    "extract_psm_only",
    "fast_window_log_likelihoods",
    "prefix_log_likelihoods",
    "select_hypotheses",
    "window_scores",
    "train_action_model",
    "window_log_likelihoods",
    # metrics
    "F1_THRESHOLDS",
    "Segment",
    "SegmentalScores",
    "action_accuracy",
    "check_segment",
    "edit_score",
    "extraction_accuracy",
    "f1_at",
    "recording_accuracy",
    "segment_mask",
    "segmental_scores",
    "segments_from_frame_labels",
]
