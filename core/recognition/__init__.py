"""Recognition: extracting known actions from long recordings (thesis 4.1.4) and its metrics.

Notation follows :mod:`core.trajectory.phmm` (S, D, P, theta) and :mod:`core.semantic.events`
(E, N_s); windows and segments are half-open sample ranges [start, end).
"""

from core.recognition.extraction import (
    KERNELS,
    MAX_OVERLAP,
    N_HYPOTHESES,
    SCORES,
    SELECTIONS,
    ActionModel,
    Background,
    Extraction,
    all_window_log_likelihoods,
    extract_action,
    extract_phmm_only,
    extract_psm_only,
    fast_window_log_likelihoods,
    prefix_log_likelihoods,
    select_hypotheses,
    train_action_model,
    window_log_likelihoods,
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

__all__ = [
    "KERNELS",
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
