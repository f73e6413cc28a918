"""Registers the grounders of fgs_grounders."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl
from fgs_grounders.config import LLMGrounderConfig, RuleGrounderConfig


@hookimpl
def fgs_register_components(registry) -> None:
    registry.add("grounder", "rule", RuleGrounderConfig)
    registry.add("grounder", "llm", LLMGrounderConfig)
