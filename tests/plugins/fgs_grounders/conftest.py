"""Shared fixtures: one rule grounder per test session (the text model loads once); the
tabletop scene and the LLM test key in the environment for the LLM grounder's tests."""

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


@pytest.fixture
def scene():
    from fgs_core.testing.scenes import make_tabletop_scene

    return make_tabletop_scene()


@pytest.fixture
def key_env(monkeypatch):
    """The environment variable that holds ``llm_chat_server.TEST_KEY``, set."""
    from llm_chat_server import TEST_KEY, TEST_KEY_ENV

    monkeypatch.setenv(TEST_KEY_ENV, TEST_KEY)
    return TEST_KEY_ENV
