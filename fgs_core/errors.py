"""The errors forecast-gs reports to the user: one line, no traceback (``fgs: error: ...``).
Every one is an ``FgsError``; the message names what was wrong and what to do."""

from __future__ import annotations

from typing import Sequence

__all__ = ["FgsError", "GroundingError", "DetectionError", "ConfigError", "ObservationError", "NotBuiltError"]


class FgsError(Exception):
    """Base class of the errors forecast-gs reports to the user (shown without a traceback)."""


class GroundingError(FgsError):
    """An instruction could not be grounded in the scene.

    ``candidates`` lists the scene objects that were considered (for ambiguous references),
    ``unparsed`` the parts of the instruction that were not understood, ``reply`` the raw
    model reply for LLM grounders.
    """

    def __init__(self, message: str, *, candidates: Sequence[str] = (), unparsed: str = "", reply: str | None = None):
        super().__init__(message)
        self.candidates = list(candidates)
        self.unparsed = unparsed
        self.reply = reply


class DetectionError(FgsError):
    """A detector could not produce instances from an observation: model weights missing, a
    vocabulary it found nothing for (the message names what it found instead)."""


class ConfigError(FgsError):
    """A configuration or input file is invalid; the message names the file and the field."""


class ObservationError(FgsError):
    """An observation is malformed (mismatched sizes, wrong depth unit, non-rigid extrinsics)."""


class NotBuiltError(FgsError):
    """A requested part of forecast-gs is not implemented yet."""
