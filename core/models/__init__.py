"""Models of one action trained from labelled segments, and their use on recordings.

The model kinds (:data:`KINDS`): ``psm`` (the events of the action's segments, Eq. (6)-(14),
phased uniformly or by the arc length of the hand's path, :class:`core.models.params.PsmParams`),
``dmp`` and ``aldmp`` (the hand path of one segment, Eq. (17)-(53)), ``phmm`` (the hand paths
of all segments with the object position as the parameter theta, Appendix A). Each kind's
parameters are a config (:mod:`core.config`) with their bounds declared next to them. A trained
model is JSON (its ``body``) plus a short ``summary`` for listings; the server stores both.
A PSM and a PHMM of each action together find the actions in a recording
(:mod:`core.models.extraction`).
"""

from core.models.extraction import (
    ActionPair,
    ExtractionOptions,
    FoundSegment,
    check_options,
    extract_actions,
    prepare_extraction,
)
from core.models.frames import frame_positions
from core.models.params import KINDS, PARAMS, check_params
from core.models.recognition import recognize
from core.models.training import Example, TrainedModel, train_model

__all__ = ["KINDS", "PARAMS", "check_params", "Example", "TrainedModel", "train_model",
           "recognize", "ActionPair", "ExtractionOptions", "FoundSegment", "check_options",
           "extract_actions", "prepare_extraction", "frame_positions"]
