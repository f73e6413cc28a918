"""Property test of task files as text (issue 32): a task YAML cut, with characters deleted,
inserted or replaced anywhere, is read or refused in one line (``task_yaml_error``, then
``parse_task``), never a YAML traceback or another exception."""

from __future__ import annotations

import os
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fgs_core.errors import FgsError

pytest.importorskip("pybullet")

EXAMPLES = int(os.environ.get("FGS_PROPERTY_EXAMPLES", "1500"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
CONF = os.path.join(os.path.dirname(__file__), "..", "..", "conf", "task")
with open(os.path.join(CONF, "sponge_near_cup.yaml"), encoding="utf-8") as _f:
    TEXT = _f.read()
NOISE = st.one_of(st.text(alphabet=st.sampled_from(list(":-[]{}#&*!|>'\"%@`,?\t\n ") + ["\x00", "\x1b", "\ufeff", "a", "0"]), max_size=6), st.sampled_from(["nan", ".inf", "-1", "~", "null", "yes"]))


@st.composite
def edited(draw):
    s = TEXT
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(s)))
        j = min(len(s), i + draw(st.integers(0, 12)))
        s = s[:i] + draw(NOISE) + s[j:]
    return s


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("tasks")


@SETTINGS
@given(text=edited())
def test_an_edited_task_file_reads_or_is_one_line(folder, text):
    from fgs_core.app.commands import read_task_yaml
    from fgs_sim.task import parse_task

    path = folder / "edited.yaml"
    path.write_text(text, encoding="utf-8")
    doc, bad = read_task_yaml(str(path))
    if bad is not None:
        assert bad.isprintable() and "\n" not in bad, bad
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            t = parse_task(doc, source=str(path))
        except FgsError as exc:
            assert str(exc).isprintable(), str(exc)
            return
    assert t.name and t.objects
