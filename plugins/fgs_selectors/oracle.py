"""``selector=oracle``: the diagnostic upper bound, simulation only.

It walks the forecast's ranking and asks the simulator, by ground truth, whether each
candidate would succeed (``env.check_candidate(candidate) -> dict(success=...)``, a what-if
in a copy of the world that leaves the episode's world untouched), and picks the first that
does. It stands for the paper's human-assisted mode: it measures the quality of the
candidate set when ranking is not the limit. It is never the method, and it refuses to run
with an env that has no ground truth.
"""

from __future__ import annotations

from typing import Any

from fgs_core.config import component_options
from fgs_core.errors import ConfigError
from fgs_core.types import Forecast
from fgs_selectors.config import OracleSelectorConfig

__all__ = ["OracleSelector"]


class OracleSelector:
    """First candidate of the ranking that succeeds by ground truth.

    ``max_checks``: at most this many what-ifs (0: all); ``include_infeasible``: also check
    candidates the scorer rejected (after the feasible ones); ``fallback``: what to return
    when none succeeds, ``best`` (the top feasible candidate, so the episode still runs and
    fails honestly) or ``none``. ``last_checks`` keeps (index, result) of the last call.
    """

    name = "oracle"

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_selectors.config.OracleSelectorConfig``, declared there once."""
        opt = self.options = component_options(OracleSelectorConfig, options, "selector=oracle")
        if opt.fallback not in ("best", "none"):
            raise ConfigError(f"selector.fallback must be 'best' or 'none', got {opt.fallback!r}")
        if opt.max_checks < 0:
            raise ConfigError(f"selector.max_checks must be >= 0, got {opt.max_checks}")
        self.last_checks: list[tuple[int, dict]] = []

    @staticmethod
    def check_env(env: Any) -> None:
        """Raise ConfigError unless ``env`` can check candidates against ground truth; call it
        when the components are built, to fail before the first episode."""
        OracleSelector._checker({"env": env})

    @staticmethod
    def _checker(context: dict[str, Any]):
        env = (context or {}).get("env")
        fn = getattr(env, "check_candidate", None)
        if env is None or not callable(fn):
            what = "no env in the selection context" if env is None else f"env {type(env).__name__} has no check_candidate()"
            raise ConfigError(
                f"selector=oracle needs the simulator (env=sim), which can check a candidate against ground "
                f"truth; {what}. Use selector=auto or selector=human with this env."
            )
        return fn

    def select(self, forecast: Forecast, context: dict[str, Any] | None = None) -> int | None:
        check = self._checker(context or {})
        order = list(forecast.feasible_ranking)
        if self.options.include_infeasible:
            order += [i for i in forecast.ranking if not forecast.scores[i].feasible]
        if self.options.max_checks:
            order = order[: self.options.max_checks]
        self.last_checks = []
        for idx in order:
            result = dict(check(forecast.candidates[idx]))
            if "success" not in result:
                raise ConfigError(f"env.check_candidate returned {sorted(result)}; it must return a dict with 'success'")
            self.last_checks.append((int(idx), result))
            if bool(result["success"]):
                return int(idx)
        if self.options.fallback == "best" and forecast.feasible_ranking:
            return int(forecast.feasible_ranking[0])
        return None
