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
pytest classes: using them requires pytest.
"""

__all__ = [
    "DetectorSuite",
    "EnvSuite",
    "FeaturesSuite",
    "GrounderSuite",
    "LabellerSuite",
    "PlannerSuite",
    "RepresentationSuite",
    "SamplerSuite",
    "ScorerSuite",
    "SelectorSuite",
]


def __getattr__(name: str):
    # The suites need pytest; importing them lazily lets `fgs_core.testing.scenes` (synthetic
    # data for benchmarks too) be used without it.
    if name in __all__:
        from fgs_core.testing import suites

        return getattr(suites, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
