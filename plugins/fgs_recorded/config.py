"""Config of ``env=recorded`` (a dataclass only; nothing heavy is imported here)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from fgs_core.options import positive


@dataclass
class RecordedEnvConfig:
    """``env=recorded``: a recorded observation (a capture folder or a nerfstudio
    ``transforms.json``) that the pipeline forecasts and plans on; it never executes.

    ``observation`` defaults to the top-level ``observation`` key (``fgs run env=recorded
    observation=PATH``); ``instruction`` overrides the one stored in the capture;
    ``depth_scale`` (metres per depth unit) overrides the capture's; ``check_depth`` warns
    when the depth looks like the wrong unit.
    """

    _target_: str = "fgs_recorded.env.RecordedEnv"
    observation: Optional[str] = "${oc.select:observation,null}"
    instruction: Optional[str] = None
    depth_scale: Optional[float] = positive(None)
    check_depth: bool = True
