"""Conformance suites: every plugin of a kind subclasses its kind's suite.

Usage, in a plugin's tests::

    import pytest
    from fgs_core.testing import SamplerSuite

    class TestMySampler(SamplerSuite):
        @pytest.fixture
        def component(self):
            return MySampler(...)

Each suite needs a ``component`` fixture (the instance under test). Suites that work on a
scene use the ``scene`` and ``task`` fixtures, defaulting to the synthetic tabletop of
``fgs_core.testing.scenes``; override them to test on your own data. The suites are plain
pytest classes: importing this module requires pytest.
"""

from fgs_core.testing.suites import (
    EnvSuite,
    FeaturesSuite,
    GrounderSuite,
    PlannerSuite,
    RepresentationSuite,
    SamplerSuite,
    ScorerSuite,
    SelectorSuite,
)

__all__ = [
    "EnvSuite",
    "FeaturesSuite",
    "GrounderSuite",
    "PlannerSuite",
    "RepresentationSuite",
    "SamplerSuite",
    "ScorerSuite",
    "SelectorSuite",
]
