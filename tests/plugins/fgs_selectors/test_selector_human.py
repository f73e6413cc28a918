"""selector=human: terminal prompt with a default and a timeout, and the Python callback."""

import io
import os

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_core.testing.suites import SelectorSuite
from fgs_core.types import Candidate, Forecast, Score
from fgs_selectors.human import HumanSelector


class TestHumanSuite(SelectorSuite):
    """Without a terminal (pytest's stdin) the selector takes its default: the best feasible."""

    @pytest.fixture
    def component(self):
        return HumanSelector(stdout=io.StringIO())


def _forecast():
    cands = [Candidate("a", np.eye(4), {"k": i}) for i in range(4)]
    scores = [
        Score(0.30, {"E": 0.1, "Phi_fcl": 0.2}),
        Score(0.05, {"E": 0.0, "Phi_fcl": 0.05}),
        Score(0.01, {"E": 0.0, "Phi_fcl": 0.01}, feasible=False, reason="collision with cup_0 (~1.0 cm deep)"),
        Score(0.10, {"E": 0.1, "Phi_fcl": 0.0}),
    ]
    return Forecast.rank(cands, scores)  # ranking: 1, 3, 0, then 2 (infeasible)


def _ask(answer, **kw):
    out = io.StringIO()
    sel = HumanSelector(stdin=io.StringIO(answer), stdout=out, **kw)
    return sel.select(_forecast(), {"run_dir": "/nonexistent/run"}), out.getvalue()


def test_prints_the_ranked_table_and_the_image_path():
    idx, text = _ask("\n")
    assert idx == 1  # Enter: the default, the best feasible
    assert "rank" in text and "Phi_fcl" in text and "collision with cup_0" in text
    assert os.path.join("/nonexistent/run", "forecast.png") in text
    lines = [l for l in text.splitlines() if l.strip()[:2] in ("*1", "2 ", "3 ", "4 ") and "candidates" not in l]
    assert [l.split()[1] for l in lines] == ["1", "3", "0", "2"]  # candidate indices, best first


def test_a_rank_number_picks_that_candidate():
    assert _ask("2\n")[0] == 3
    assert _ask("#0\n")[0] == 0
    assert _ask("n\n")[0] is None


def test_invalid_answers_are_asked_again_then_defaulted():
    idx, text = _ask("seven\n9\n3\n")
    assert idx == 0 and text.count("not a choice") == 2
    idx, text = _ask("x\ny\nz\n")
    assert idx == 1 and "taking the default" in text


def test_an_infeasible_choice_is_allowed_with_a_note():
    idx, text = _ask("4\n")
    assert idx == 2 and "rejected by the scorer" in text


def test_timeout_takes_the_default():
    r, w = os.pipe()
    try:
        with os.fdopen(r) as rf:
            out = io.StringIO()
            sel = HumanSelector(stdin=rf, stdout=out, timeout_s=0.2)
            assert sel.select(_forecast(), {}) == 1
            assert "no answer in 0.2 s" in out.getvalue()
    finally:
        os.close(w)


def test_default_none():
    assert _ask("\n", default="none")[0] is None


def test_callback():
    seen = {}

    def pick(forecast, context):
        seen["ctx"] = context
        return forecast.ranking[2]

    sel = HumanSelector(callback=pick)
    assert sel.select(_forecast(), {"task": "t"}) == 0 and seen["ctx"] == {"task": "t"}
    with pytest.raises(ConfigError, match="candidate index"):
        HumanSelector(callback=lambda f, c: 17).select(_forecast(), {})


def test_callback_by_import_path():
    sel = HumanSelector(callback="fgs_selectors.auto:AutoSelector")  # a callable class: wrong signature is the user's
    assert callable(sel.callback)
    with pytest.raises(ConfigError, match="cannot import"):
        HumanSelector(callback="no_such_module:fn")


def test_bad_config():
    with pytest.raises(ConfigError, match="best' or 'none"):
        HumanSelector(default="first")
