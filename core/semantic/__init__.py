"""The semantic level: event sequences, PSMs (thesis 2.1.2), SECs (2.1.1), subsequence scoring.

Notation is fixed once in :mod:`core.semantic.events` (E, phi, N_s, O_i), the PSM in
:mod:`core.semantic.psm` (classification in :mod:`core.semantic.classification`, the exact
cross-validation in :mod:`core.semantic.cross_validation`), the SEC conventions in
:mod:`core.semantic.sec`; the vision pipeline (RGB-D -> relations -> events) is the subpackage
:mod:`core.semantic.vision`.
"""

from core.semantic.classification import (
    Classification,
    SemanticModel,
    classify,
    unknown_threshold,
)
from core.semantic.cross_validation import (
    CrossTaskResult,
    cross_task_likelihoods,
    expected_log_likelihood,
    expected_log_likelihood_enumerated,
    leave_one_out_log_likelihood,
)
from core.semantic.events import (
    PHASES,
    EventSequence,
    arc_length_phase,
    check_events,
    check_n_states,
    check_phase,
    min_sequence_length,
    observations,
    sequence_phase,
    state_index,
    uniform_phase,
    uniform_state_index,
)
from core.semantic.kde_psm import DEFAULT_FLOOR, KDEPSM, event_phases, train_kde_psm
from core.semantic.path_windows import (
    BLOCK_CELLS,
    path_window_cells,
    score_path_windows,
    top_path_windows,
)
from core.semantic.plots import confusion_figure, psm_bar_figure
from core.semantic.psm import (
    DEFAULT_EPS,
    PSM,
    check_eps,
    log_likelihood,
    log_likelihood_observations,
    sample_events,
    train_psm,
    train_psm_from_observations,
)
from core.semantic.sec import (
    ABSENT,
    NOT_TOUCHING,
    RELATION_CODES,
    TOUCHING,
    SemanticEventChain,
    check_codes,
    check_relations,
    denoise_relations,
    drop_static_rows,
    enforce_single_contact,
    event_chain,
    events_from_relations,
    remove_flicker,
)
from core.semantic.sec_similarity import (
    SECClassifier,
    SECSimilarity,
    row_similarity,
    sec_similarity,
)
from core.semantic.subsequence import (
    SubsequenceScores,
    score_subsequences,
    score_subsequences_naive,
    top_subsequences,
    window_bin_bounds,
    window_count,
)

__all__ = [
    # events
    "PHASES",
    "EventSequence",
    "arc_length_phase",
    "check_events",
    "check_n_states",
    "check_phase",
    "min_sequence_length",
    "observations",
    "sequence_phase",
    "state_index",
    "uniform_phase",
    "uniform_state_index",
    # psm
    "DEFAULT_EPS",
    "PSM",
    "Classification",
    "CrossTaskResult",
    "SemanticModel",
    "check_eps",
    "classify",
    "cross_task_likelihoods",
    "expected_log_likelihood",
    "expected_log_likelihood_enumerated",
    "leave_one_out_log_likelihood",
    "log_likelihood",
    "log_likelihood_observations",
    "sample_events",
    "train_psm",
    "train_psm_from_observations",
    "unknown_threshold",
    # kde_psm
    "DEFAULT_FLOOR",
    "KDEPSM",
    "event_phases",
    "train_kde_psm",
    # path_windows
    "BLOCK_CELLS",
    "path_window_cells",
    "score_path_windows",
    "top_path_windows",
    # subsequence
    "SubsequenceScores",
    "score_subsequences",
    "score_subsequences_naive",
    "top_subsequences",
    "window_bin_bounds",
    "window_count",
    # sec
    "ABSENT",
    "NOT_TOUCHING",
    "RELATION_CODES",
    "TOUCHING",
    "SECClassifier",
    "SECSimilarity",
    "SemanticEventChain",
    "check_codes",
    "check_relations",
    "denoise_relations",
    "drop_static_rows",
    "enforce_single_contact",
    "event_chain",
    "events_from_relations",
    "remove_flicker",
    "row_similarity",
    "sec_similarity",
    # plots
    "confusion_figure",
    "psm_bar_figure",
]
