"""Shared fixtures: one rule grounder per test session (the text model loads once)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def rule_grounder():
    from fgs_grounders.rule import RuleGrounder

    return RuleGrounder()


@pytest.fixture(scope="session")
def rule_grounder_pick_best():
    from fgs_grounders.rule import RuleGrounder

    return RuleGrounder(pick_best=True)
