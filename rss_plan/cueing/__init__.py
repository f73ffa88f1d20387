"""Motion cueing: vehicle telemetry in, cue poses inside the exact workspace, streamed setpoints out.

The pipeline, one module each: :mod:`.telemetry` (samples, refusals, CSV and JSON-lines files)
and :mod:`.udp` (game packets: Codemasters/EA F1, Live for Speed OutSim, X-Plane RREF) ->
the cue model (:mod:`.washout`, the classical washout over :mod:`.filters`; ``METHODS`` in
:mod:`.run` maps ``[cueing] method`` to it) -> :mod:`.limiter` (exact workspace limiter) ->
:class:`rss_plan.Streamer` (:mod:`.run`: files on their own clock; :mod:`.live`: UDP on the wall
clock) -> :mod:`.report` (felt motion). Frames, units and signs: ``CONVENTIONS.md``, "Motion cueing".
"""

from .config import GRAVITY, CueConfig, CueMethod, RotationChannel, TiltChannel, TranslationChannel, WashoutConfig
from .limiter import Limited, WorkspaceLimiter
from .report import FeltMotion, felt_motion
from .run import METHODS, CueModel, CueResult, CueSession, CueStatus, SetpointLog, cue
from .telemetry import SampleChecker, SampleReason, SampleRefusal, TelemetrySample, read_telemetry_file
from .washout import Washout, WashoutStep, WashoutTrace, channel_transfer_functions, washout_response

__all__ = [
    "GRAVITY",
    "CueConfig",
    "CueMethod",
    "TranslationChannel",
    "TiltChannel",
    "RotationChannel",
    "WashoutConfig",
    "Washout",
    "WashoutStep",
    "WashoutTrace",
    "washout_response",
    "channel_transfer_functions",
    "WorkspaceLimiter",
    "Limited",
    "TelemetrySample",
    "SampleReason",
    "SampleRefusal",
    "SampleChecker",
    "read_telemetry_file",
    "CueModel",
    "METHODS",
    "CueSession",
    "CueStatus",
    "CueResult",
    "SetpointLog",
    "cue",
    "FeltMotion",
    "felt_motion",
]
