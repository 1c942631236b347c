"""Uploaded recordings: receive, unpack safely, check, store atomically; each file read once.

An upload is either a ``.zip`` of a recording folder (DESIGN.md "Data") or loose files:
``recording.json`` with its data files, or data files alone (``trajectory.npz`` or ``.csv``,
``events.npz`` or ``.json``, ``rgbd.npz``, a video ``.mp4``/``.avi``) with the ``task`` (and
``fps``) given as form fields, or one motion file alone (``.bvh``, a DeepMimic ``.txt`` or
``.json``, joint positions as ``.csv`` or ``.npy`` with the form field ``joint_map``; ``unit``
and ``up_axis`` where the kind needs them, :mod:`core.motion.read`), which becomes a recording
with ``skeleton.npz`` and a joint's path as ``trajectory.npz`` (:mod:`core.io.motion`: the frame
clock runs at the capture's rate unless ``fps`` is given; an NPY's ``fps`` is its rate).
Everything is written into a private staging folder first; only
a recording that validates is moved into place, under a fresh id. Whatever fails leaves no file
behind.

Each uploaded file is read once, and the video is decoded once and never re-encoded:

- a folder (``recording.json`` and its files, loose or zipped) is validated once
  (:func:`core.io.check_recording`); its files are then moved into place byte for byte
  (:func:`core.io.adopt_recording`), and the recording returned is built from what validation
  read, not loaded again;
- loose data files are parsed once each and written once, as the format's files, after the
  format's checks on the arrays in memory (:func:`core.io.store_recording`); a video is
  scanned once while streaming (:func:`core.io.scan_video`: frames counted, frame size and
  count checked against the limits) and moved in as it came: an ``.mp4`` becomes the
  recording's ``rgb.mp4``, an ``.avi`` its ``rgb.avi`` (the format holds either), byte for byte.
  No upload is transcoded.

Zip archives are checked before extraction: member names must be relative, without ``..``,
absolute paths or links; the declared uncompressed total must stay under the limit (zip bombs),
and extraction counts real bytes against the same limit.
"""

from core.motion.read import MotionOptions
from server.uploads.assemble import LOOSE_SUFFIXES, MOTION_TEXT_COST, assemble_recording
from server.uploads.staging import StagedFile, Staging, UploadTooLarge

__all__ = ["UploadTooLarge", "StagedFile", "Staging", "assemble_recording", "LOOSE_SUFFIXES",
           "MOTION_TEXT_COST", "MotionOptions"]
