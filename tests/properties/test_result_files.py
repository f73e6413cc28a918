"""Property tests over the result files others may hand you (results.jsonl, summary.json) and
over the writers: random corruptions give valid records or one line (a ``ConfigError``), never
another exception, and a write cut short at a random size never leaves a torn file."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile

from corruption import JSON_VALUES, corrupted
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fgs_core.app.atomic import OutputError, append_line, write_json
from fgs_core.app.bench import append_result, repair_results, summarize
from fgs_core.app.records import read_summary, record_problem, scan_records, summary_problem
from fgs_core.errors import ConfigError
from fgs_core.testing.files import file_size_limit

EXAMPLES = int(os.environ.get("FGS_PROPERTY_EXAMPLES", "750"))  # per test; 3000 in all
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

RECORD = {"task": "apple_to_bowl", "seed": 3, "variant": "auto", "instruction": "put the apple in the bowl", "success": True,
          "config_digest": "0123abcd", "failure_reason": None, "forecast_error_cm": 0.8, "target_error_cm": None,
          "timings_s": {"observe": 0.5, "execution": 1.5, "total": 4.0}, "trial_dir": "trials/seed_003",
          "plan": {"status": "ok", "segments": []}, "outcome_details": {"executed": True, "events": [{"event": "grasp"}]},
          "files": {"trajectory_json": "trajectory.json"}}
SUMMARY = summarize([dict(RECORD, seed=s, success=s % 3 != 0) for s in range(6)], "apple_to_bowl", "auto")

# in memory where there is a tmpfs: every write syncs, which a disk makes slow and a tmpfs does not
from fgs_core.app.report import load_paper_table  # noqa: E402

PAPER = load_paper_table()
_DIR = tempfile.mkdtemp(prefix="fgs-props-", dir="/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None)


def _one_line(exc: BaseException) -> None:
    text = str(exc)
    assert text and "\n" not in text.strip() and "Traceback" not in text, text


def _lines(valid: list[str], junk: list[str], order: list[int]) -> list[str]:
    out = list(valid)
    for j, k in zip(junk, order):
        out.insert(k % (len(out) + 1), j)
    return out


LINE = st.one_of(JSON_VALUES.map(json.dumps), corrupted(RECORD).map(json.dumps), st.text(max_size=30),
                 st.binary(max_size=30).map(lambda b: b.decode("latin-1")))


@SETTINGS
@given(junk=st.lists(LINE, max_size=4), order=st.lists(st.integers(0, 10), min_size=4, max_size=4),
       cut=st.one_of(st.none(), st.integers(0, 4000)))
def test_a_corrupted_results_file_gives_valid_records_only(junk, order, cut):
    path = os.path.join(_DIR, "results.jsonl")
    valid = [json.dumps(dict(RECORD, seed=s)) for s in range(3)]
    text = "\n".join(_lines(valid, [j.replace("\n", " ").replace("\r", " ") for j in junk], order)) + "\n"
    data = text.encode("utf-8", "surrogatepass")
    if cut is not None:
        data = data[: cut % (len(data) + 1)]  # a file cut short anywhere
    with open(path, "wb") as f:
        f.write(data)
    records, skipped = scan_records(path)
    assert all(record_problem(r) is None for r in records)
    summarize(records, "t", "v")  # what bench, merge and export do with them: no exception
    repair_results(path)
    append_result(path, dict(RECORD, seed=99))
    with open(path, "rb") as f:
        tail = f.read().rsplit(b"\n", 2)
    assert json.loads(tail[-2])["seed"] == 99 and tail[-1] == b""  # the appended line is whole, and last
    assert scan_records(path)[0][-1]["seed"] == 99


@SETTINGS
@given(summary=st.one_of(corrupted(SUMMARY), JSON_VALUES))
def test_a_corrupted_summary_is_valid_or_one_config_error(summary):
    from fgs_core.app.report import build_table

    path = os.path.join(_DIR, "summary.json")
    with open(path, "w") as f:
        json.dump(summary, f)
    try:
        s = read_summary(path)
    except ConfigError as exc:
        _one_line(exc)
        return
    assert summary_problem(s) is None
    s["_path"] = path
    build_table([s], paper=PAPER)  # what fgs report does with it: no exception


@SETTINGS
@given(old=JSON_VALUES, new=JSON_VALUES, room=st.integers(0, 200))
def test_a_whole_write_cut_at_any_size_leaves_the_old_file_or_the_new(old, new, room):
    path = os.path.join(_DIR, "doc.json")
    write_json(path, old)
    try:
        with file_size_limit(room):
            write_json(path, new)
    except OutputError as exc:
        _one_line(exc)
    with open(path) as f:
        got = json.load(f)
    assert json.dumps(got) in (json.dumps(old), json.dumps(new))
    assert not [p for p in os.listdir(_DIR) if ".tmp" in p]


@SETTINGS
@given(records=st.lists(JSON_VALUES, min_size=1, max_size=4), room=st.integers(0, 600))
def test_an_append_cut_at_any_size_leaves_complete_lines_only(records, room):
    path = os.path.join(_DIR, "lines.jsonl")
    with contextlib.suppress(FileNotFoundError):
        os.remove(path)
    written = []
    with file_size_limit(room):
        for r in records:
            try:
                append_line(path, json.dumps(r))
                written.append(r)
            except OutputError as exc:
                _one_line(exc)
    data = open(path, "rb").read() if os.path.exists(path) else b""
    assert data == b"".join(json.dumps(r).encode() + b"\n" for r in written)
