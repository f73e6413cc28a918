"""``selector=auto``: the best-scored feasible candidate."""

from __future__ import annotations

from typing import Any

from fgs_core.types import Forecast

__all__ = ["AutoSelector"]


class AutoSelector:
    """argmin of the score over the feasible candidates (the forecast's ranking puts them
    first, by total ascending); None when no candidate is feasible."""

    name = "auto"

    def select(self, forecast: Forecast, context: dict[str, Any] | None = None) -> int | None:
        feasible = forecast.feasible_ranking
        return int(feasible[0]) if feasible else None
