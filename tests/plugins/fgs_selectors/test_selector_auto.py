"""selector=auto: the argmin over feasible candidates."""

import numpy as np
import pytest

from fgs_core.testing.suites import SelectorSuite
from fgs_core.types import Candidate, Forecast, Score
from fgs_selectors.auto import AutoSelector


class TestAutoSuite(SelectorSuite):
    @pytest.fixture
    def component(self):
        return AutoSelector()


def test_auto_picks_the_lowest_feasible_total():
    cands = [Candidate("a", np.eye(4)) for _ in range(4)]
    scores = [Score(2.0), Score(0.1, feasible=False, reason="collision"), Score(0.5), Score(0.7)]
    assert AutoSelector().select(Forecast.rank(cands, scores), {}) == 2
