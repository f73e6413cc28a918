"""Configs of the selectors (dataclasses only; nothing heavy is imported here)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

from fgs_core.options import non_negative, positive


@dataclass
class AutoSelectorConfig:
    """The best-scored feasible candidate (argmin of the composite score)."""

    _target_: str = "fgs_selectors.auto.AutoSelector"


@dataclass
class HumanSelectorConfig:
    """A person picks from the ranked candidates: terminal prompt, or a Python callback."""

    _target_: str = "fgs_selectors.human.HumanSelector"
    timeout_s: float = non_negative(60.0)  # 0: wait forever
    default: str = "best"  # best | none: taken on Enter, timeout or without a terminal
    top: int = positive(10)  # ranked candidates shown
    show_infeasible: bool = True
    callback: Optional[Any] = None  # "module:function" taking (forecast, context) -> index or None


@dataclass
class OracleSelectorConfig:
    """Simulation only: the first ranked candidate that succeeds by ground truth (a
    diagnostic upper bound, never the method)."""

    _target_: str = "fgs_selectors.oracle.OracleSelector"
    max_checks: int = non_negative(0)  # 0: all
    include_infeasible: bool = False
    fallback: str = "best"  # best | none, when no candidate succeeds
