"""The rule grounder on the instruction set: accuracy >= 95 %, every negative case rejected."""

from __future__ import annotations

import statistics
from pathlib import Path

import pytest

from fgs_grounders.instruction_set import evaluate, load_instruction_set, summarize

SET = Path(__file__).with_name("instructions.yaml")


@pytest.fixture(scope="module")
def results(rule_grounder):
    scenes, cases = load_instruction_set(SET)
    return evaluate(rule_grounder, scenes, cases)


def _failures(rs):
    return "\n".join(
        f"[{r.case.scene}] {r.case.text!r}: expected "
        + ("an error" if r.case.error else f"{r.case.object} {r.case.relation} {r.case.reference}")
        + f", got {r.got}"
        for r in rs
        if not r.ok
    )


def test_set_is_large_and_covers_the_paper_tasks(results):
    assert len(results) >= 150
    scenes = {r.case.scene for r in results}
    assert {"apple_to_bowl", "cutter_to_box", "sponge_to_tray"} <= scenes and len(scenes) >= 6
    assert sum(r.case.error for r in results) >= 30


def test_accuracy_at_least_95_percent(results):
    s = summarize(results)
    assert s["accuracy"] >= 0.95, _failures(results)


def test_every_negative_case_raises_grounding_error(results):
    neg = [r for r in results if r.case.error]
    bad = [r for r in neg if not r.ok]
    assert not bad, _failures(bad)
    assert all("error" in r.got for r in neg)  # a GroundingError, not another exception


def test_paper_tasks_all_right(results):
    paper = [r for r in results if "paper" in r.case.tags]
    assert len(paper) >= 10 and all(r.ok for r in paper), _failures(paper)


def test_median_grounding_time_under_50_ms(results):
    assert statistics.median(r.seconds for r in results) < 0.05
