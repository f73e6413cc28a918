"""Configs of the selectors (dataclasses only; nothing heavy is imported here)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional


@dataclass
class AutoSelectorConfig:
    """The best-scored feasible candidate (argmin of the composite score)."""

    _target_: str = "fgs_selectors.auto.AutoSelector"
