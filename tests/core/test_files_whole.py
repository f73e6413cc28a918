"""Every file written whole, every record checked when read back (issue 32, findings 3-5).

A full disk is made real where it matters: ``file_size_limit`` lowers this process's
RLIMIT_FSIZE, so the kernel refuses a write past that size with EFBIG (Python ignores the
SIGXFSZ that comes with it), exactly where a full disk would refuse it with ENOSPC.
"""

from __future__ import annotations

import errno
import json
import os
import resource
import socket
import subprocess
import sys

import numpy as np
import pytest

from fgs_core.app.atomic import OutputError, append_line, replacing, write_json
from fgs_core.app.bench import RESULTS, append_result, read_results, run_bench, summarize, write_summary
from fgs_core.app.records import read_cache_entry, read_records, read_summary, record_problem, scan_records
from fgs_core.app.trajectory import write_trajectory
from fgs_core.errors import ConfigError, FgsError
from fgs_core.testing.files import file_size_limit
from fgs_core.types import EpisodeResult, JointTrajectory, Outcome, Plan, PlanSegment


def _cli(*args, cwd=None, timeout=180):
    return subprocess.run([sys.executable, "-m", "fgs_core.app.cli", *args], capture_output=True, text=True, timeout=timeout, cwd=cwd)


def _one_error_line(proc, *needles):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("fgs: error: ") and sum(line.startswith("fgs: error:") for line in proc.stderr.splitlines()) == 1, proc.stderr
    for n in needles:
        assert n in last, last
    return last


def _plan(n=400):
    t = np.linspace(0.0, 4.0, n)
    q = np.stack([np.sin(t), np.cos(t), t / 4], axis=1)
    return Plan(status="ok", segments=(PlanSegment("transport", JointTrajectory(("j1", "j2", "j3"), t, q), "closed"),))


def _record(seed, **kw):
    rec = {"task": "t", "seed": seed, "variant": "v", "success": bool(seed % 2), "config_digest": "d1", "timings_s": {"total": 1.0}}
    rec.update(kw)
    return rec


# --------------------------------------------------------------------------- finding 3: files written in part


def test_a_trajectory_cut_by_the_disk_leaves_no_torn_file(tmp_path):
    stem = str(tmp_path / "trajectory")
    with file_size_limit(20_000), pytest.raises(OutputError, match=r"cannot write .*trajectory\.json: File too large"):
        write_trajectory(_plan(), stem)
    assert os.listdir(tmp_path) == []  # no torn trajectory.json, no temporary file
    write_trajectory(_plan(), stem)
    good = {p: open(os.path.join(tmp_path, p), "rb").read() for p in os.listdir(tmp_path)}
    with file_size_limit(20_000), pytest.raises(OutputError):
        write_trajectory(_plan(800), stem)  # a longer plan over the old files: they stay whole
    assert {p: open(os.path.join(tmp_path, p), "rb").read() for p in os.listdir(tmp_path)} == good


def _short_plan(n=400):
    """A plan whose numbers are short in JSON (0.5) and long in the CSV (0.500000): its CSV is the larger file."""
    t = np.arange(n) * 0.25
    q = np.stack([(np.arange(n) % 4) * 0.5] * 3, axis=1)
    return Plan(status="ok", segments=(PlanSegment("t", JointTrajectory(("j1", "j2", "j3"), t, q, np.zeros_like(q)), "open"),))


def test_a_csv_trajectory_cut_by_the_disk_is_not_left_torn(tmp_path):
    stem = str(tmp_path / "trajectory")
    write_trajectory(_short_plan(), stem)
    sizes = {p: os.path.getsize(tmp_path / p) for p in os.listdir(tmp_path)}
    assert sizes["trajectory.csv"] > sizes["trajectory.json"] + 1000
    for p in sizes:
        os.remove(tmp_path / p)
    with file_size_limit(sizes["trajectory.json"] + 500), pytest.raises(OutputError, match=r"trajectory\.csv: File too large"):
        write_trajectory(_short_plan(), stem)
    assert os.listdir(tmp_path) == ["trajectory.json"]  # written whole; no torn trajectory.csv, no temporary file


def test_a_results_line_cut_by_the_disk_is_cut_off_again(tmp_path):
    path = str(tmp_path / RESULTS)
    append_result(path, _record(0))
    before = open(path, "rb").read()
    with file_size_limit(len(before) + 40), pytest.raises(OutputError, match="results.jsonl: File too large"):
        append_result(path, _record(1, note="x" * 200))
    assert open(path, "rb").read() == before  # ends with its last complete line, as docs/security.md says
    assert [r["seed"] for r in read_results(path)] == [0]


def test_append_line_refuses_text_of_two_lines(tmp_path):
    with pytest.raises(ValueError):
        append_line(str(tmp_path / "x.jsonl"), '{"a": 1}\n{"b": 2}')


def test_a_failed_whole_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = str(tmp_path / "summary.json")
    write_json(path, {"a": 1})
    with pytest.raises(RuntimeError), replacing(path) as f:
        f.write('{"a": ')
        raise RuntimeError("the writer failed half way")
    assert json.load(open(path)) == {"a": 1} and os.listdir(tmp_path) == ["summary.json"]
    with file_size_limit(100), pytest.raises(OutputError, match=rf"cannot write {path}: File too large"):
        write_json(path, {"a": "x" * 1000})
    assert json.load(open(path)) == {"a": 1} and os.listdir(tmp_path) == ["summary.json"]


def test_an_output_error_is_an_fgs_error_and_an_oserror_naming_the_folder(tmp_path):
    with file_size_limit(10), pytest.raises(OutputError) as info:
        write_json(str(tmp_path / "x.json"), {"a": "x" * 100})
    exc = info.value
    assert isinstance(exc, FgsError) and isinstance(exc, OSError) and exc.errno == errno.EFBIG
    assert str(tmp_path) in str(exc) and "\n" not in str(exc)


def test_outputs_are_as_open_as_any_other_file(tmp_path):
    write_json(str(tmp_path / "x.json"), {})
    umask = os.umask(0)
    os.umask(umask)
    assert (os.stat(tmp_path / "x.json").st_mode & 0o777) == 0o666 & ~umask


def _shard(d, seeds):
    os.makedirs(d / ".hydra")
    (d / ".hydra" / "overrides.yaml").write_text("- task=t\n")
    for s in seeds:
        append_result(str(d / RESULTS), _record(s))
    write_summary(str(d), summarize([_record(s) for s in seeds], "t", "v"))


def test_fgs_merge_cut_by_the_disk_leaves_no_results_tmp(tmp_path):
    from fgs_core.app.merge import merge_runs

    _shard(tmp_path / "a", range(0, 40))
    _shard(tmp_path / "b", range(40, 80))
    with file_size_limit(2_000), pytest.raises(OutputError, match="results.jsonl"):
        merge_runs([str(tmp_path / "a"), str(tmp_path / "b")], str(tmp_path / "out"))
    left = [os.path.join(d, f) for d, _, fs in os.walk(tmp_path / "out") for f in fs]
    assert not [p for p in left if ".tmp" in p], left


@pytest.mark.parametrize("command", ["report", "merge", "export"])
def test_an_output_folder_that_cannot_be_made_is_one_line(tmp_path, command):
    _shard(tmp_path / "a", range(0, 3))
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    out = str(blocker / "sub")
    args = {"report": ["report", str(tmp_path / "a"), "--out", out, "--no-paper"],
            "merge": ["merge", str(tmp_path / "a"), "--out", out],
            "export": ["export", "lerobot", str(tmp_path / "a"), "--out", out]}[command]
    if command == "export":
        pytest.importorskip("pyarrow")
        _executed_trial(tmp_path / "a", 7)
    proc = _cli(*args)
    _one_error_line(proc, str(blocker))


def test_a_full_output_folder_for_report_is_one_line_naming_it(tmp_path):
    """RLIMIT_FSIZE is inherited: fgs report's child writes its table into a "full" folder."""
    _shard(tmp_path / "a", range(0, 3))
    out = tmp_path / "rep"

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (200, resource.RLIM_INFINITY))

    proc = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "report", str(tmp_path / "a"), "--out", str(out)],
                          capture_output=True, text=True, timeout=180, preexec_fn=limit)
    _one_error_line(proc, str(out), "File too large")
    assert not [p for p in os.listdir(out) if ".tmp" in p]


def test_a_lock_that_the_disk_refused_is_not_left_empty(tmp_path, monkeypatch):
    from fgs_core.app import runlock

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(runlock, "_owner", lambda: {"pid": os.getpid(), "pad": "x" * 100})
    with file_size_limit(10), pytest.raises(OSError):
        with runlock.locked(str(tmp_path)):
            pass
    assert not (tmp_path / runlock.LOCK_NAME).exists()  # else every later run is refused by an unknown owner


def _snapshot(root):
    out = {}
    for d, _, files in os.walk(root):
        for f in files:
            p = os.path.join(d, f)
            st = os.stat(p)
            out[os.path.relpath(p, root)] = (open(p, "rb").read(), st.st_mtime_ns)
    return out


@pytest.mark.parametrize("refusal", ["locked", "option"])
@pytest.mark.parametrize("command", ["run", "bench"])
def test_a_refused_run_touches_none_of_the_existing_runs_files(tmp_path, command, refusal):
    """A second writer of a locked run, or a run refused for an option value, changes nothing
    of the run directory: its saved config (.hydra/) still matches its results."""
    from fgs_core.app.runlock import LOCK_NAME

    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    for name, text in (("config.yaml", "seed: 0\n"), ("hydra.yaml", "hydra: {}\n"), ("overrides.yaml", "- seed=0\n")):
        (run / ".hydra" / name).write_text(text)
    if refusal == "locked":
        (run / f"{command}.log").write_text("")
        (run / LOCK_NAME).write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "started": "now", "command": "fgs run"}))
    before = _snapshot(run)
    override, says = ("seed=5", "is being written by pid") if refusal == "locked" else \
        ("planner.collision_margin=-0.01", "planner.collision_margin=-0.01: must be at least 0")
    proc = _cli(command, override, "representation=pointcloud", f"hydra.run.dir={run}")
    _one_error_line(proc, says)
    assert _snapshot(run) == before


def _executed_trial(bench, seed, executed=True):
    from fgs_core.app.recorder import save_png

    trial_dir = bench / "trials" / f"seed_{seed:03d}"
    trial_dir.mkdir(parents=True)
    files = {k: os.path.basename(v) for k, v in write_trajectory(_plan(40), str(trial_dir / "trajectory")).items()}
    img = np.full((8, 8, 3), 90, np.uint8)
    files["before"] = save_png(img, str(trial_dir), "before.png")
    files["after"] = save_png(img, str(trial_dir), "after.png")
    details = {"executed": False, "measured": False} if not executed else {"events": []}
    result = EpisodeResult(task="t", seed=seed, instruction="put the apple in the bowl", variant="v", plan=_plan(40),
                           outcome=Outcome(success=False, failure_reason=None, forecast_error_cm=None, details=details),
                           failure_reason=None, timings_s={"observe": 0.1, "execution": 0.0, "total": 1.0}, files=files)
    record = result.to_json()
    record.update(config_digest="d1", trial_dir=os.path.relpath(trial_dir, bench))
    append_result(str(bench / RESULTS), record)


# --------------------------------------------------------------------------- finding 5: export of what never ran


def test_export_leaves_out_the_trials_the_env_never_executed(tmp_path):
    pytest.importorskip("pyarrow")
    from fgs_lerobot.export import executed, export_lerobot

    _executed_trial(tmp_path / "b", 0, executed=False)  # a recorded capture: planned, nothing to run it on
    _executed_trial(tmp_path / "b", 1, executed=True)
    recs = read_results(str(tmp_path / "b" / RESULTS))
    assert "execution" in recs[0]["timings_s"] and not executed(recs[0]) and executed(recs[1])
    done = export_lerobot([str(tmp_path / "b")], str(tmp_path / "ds"))
    assert done["episodes"] == 1 and done["skipped"] == {"not_executed": 1}


def test_export_of_only_unexecuted_trials_is_one_line_saying_so(tmp_path):
    pytest.importorskip("pyarrow")
    _executed_trial(tmp_path / "b", 0, executed=False)
    proc = _cli("export", "lerobot", str(tmp_path / "b"), "--out", str(tmp_path / "ds"))
    _one_error_line(proc, "none of the 1 trial(s)", "not_executed: 1")
    assert not (tmp_path / "ds").exists()


# --------------------------------------------------------------------------- finding 4: records checked on read

BAD_LINES = ['[1, 2, 3]', '"a string"', '{"seed": "3", "task": "t"}', '{"task": "t", "success": true}', '{"seed": -1}',
             '{"seed": true}', '{"seed": 4, "timings_s": [1]}', '{"seed": 5, "trial_dir": "/etc"}', "null", "{not json",
             '{"seed": 6, "forecast_error_cm": NaN}', '{"seed": 7, "plan": "ok"}', '{"seed": 8, "outcome_details": {"executed": "no"}}']


def _bench_with_bad_lines(d):
    d.mkdir(parents=True, exist_ok=True)
    lines = [json.dumps(_record(0))] + BAD_LINES + [json.dumps(_record(1))]
    (d / RESULTS).write_text("\n".join(lines) + "\n")
    return d / RESULTS


def test_invalid_results_lines_are_named_by_file_and_line_and_skipped(tmp_path, caplog):
    path = _bench_with_bad_lines(tmp_path / "b")
    records, skipped = scan_records(str(path))
    assert [r["seed"] for r in records] == [0, 1]
    assert [n for n, _ in skipped] == list(range(2, 2 + len(BAD_LINES)))
    assert "no 'seed' field" in dict(skipped)[5] and "'seed' is \"3\"" in dict(skipped)[4]
    caplog.clear()
    read_records(str(path))
    assert f"{path}:2: skipped, not a trial record" in caplog.text and f"{path}:{1 + len(BAD_LINES)}:" in caplog.text


def test_a_resumed_bench_skips_invalid_lines_with_a_warning(tmp_path, caplog):
    from omegaconf import OmegaConf

    path = _bench_with_bad_lines(tmp_path)
    cfg = OmegaConf.create({"task": {"name": "t"}, "variant": "v", "trials": 2, "first_seed": 0})
    from fgs_core.app.bench import config_digest

    digest = config_digest(OmegaConf.to_container(cfg, resolve=True))
    text = path.read_text().replace('"config_digest": "d1"', f'"config_digest": "{digest}"')
    path.write_text(text)
    summary = run_bench(cfg, str(tmp_path), None, [], progress=False)  # both seeds done: nothing to run
    assert summary["seeds"] == [0, 1] and summary["trials"] == 2
    assert f"{path}:3: skipped" in caplog.text


def test_merge_and_export_take_the_valid_lines_of_a_file_with_invalid_ones(tmp_path):
    _bench_with_bad_lines(tmp_path / "b")
    proc = _cli("merge", str(tmp_path / "b"), "--out", str(tmp_path / "m"))
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert "t/v 1/2 (seeds 0..1" in proc.stdout and f"{RESULTS}:2: skipped" in proc.stderr
    pytest.importorskip("pyarrow")
    proc = _cli("export", "lerobot", str(tmp_path / "b"), "--out", str(tmp_path / "ds"))
    _one_error_line(proc, "none of the 2 trial(s)")


@pytest.mark.parametrize("summary", ["[]", '"text"', "{}", '{"task": "t", "variant": "v", "trials": "2", "successes": 1}',
                                     '{"task": "t", "variant": "v", "trials": 2, "successes": 3}',
                                     '{"task": "t", "variant": "v", "trials": 2, "successes": 1, "max_consecutive": "x"}', "{"])
def test_a_summary_that_is_not_one_is_one_line_in_report(tmp_path, summary):
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "summary.json").write_text(summary)
    with pytest.raises(ConfigError, match=r"summary\.json: "):
        read_summary(str(tmp_path / "b" / "summary.json"))
    proc = _cli("report", str(tmp_path / "b"), "--out", str(tmp_path / "rep"))
    _one_error_line(proc, "summary.json")


def test_a_report_with_zero_trial_columns_compares_without_dividing_by_zero(tmp_path):
    from fgs_core.app.report import write_report

    for name, variant, trials in (("a", "x", 0), ("b", "rekep", 2)):
        (tmp_path / name).mkdir()
        write_summary(str(tmp_path / name), summarize([_record(s) for s in range(trials)], "t", variant))
    paths = write_report([str(tmp_path / "a"), str(tmp_path / "b")], str(tmp_path / "rep"), against="rekep")
    assert os.path.isfile(paths["markdown"])


def test_a_corrupt_cache_file_is_a_miss(tmp_path, caplog):
    p = tmp_path / "entry.json"
    for text in ("", "[1]", '{"reply": 3}', "{", '{"request": {}}'):
        p.write_text(text)
        assert read_cache_entry(str(p), {"reply": str}) is None
    p.write_text('{"request": {}, "reply": "ok"}')
    assert read_cache_entry(str(p), {"reply": str}) == {"request": {}, "reply": "ok"}
    assert "a cache file that is not an entry" in caplog.text


def test_a_record_fgs_bench_wrote_is_valid():
    rec = EpisodeResult(task="t", seed=2, instruction="x").to_json()
    rec.update(config_digest="d", trial_dir="trials/seed_002")
    assert record_problem(rec) is None


def test_fgs_capture_into_an_existing_capture_needs_overwrite(tmp_path):
    pytest.importorskip("fgs_recorded")
    folder = tmp_path / "cap"
    (folder / "rgb").mkdir(parents=True)
    (folder / "capture.json").write_text('{"format": "fgs-capture", "version": 1, "cameras": []}')
    (folder / "rgb" / "cam0.png").write_bytes(b"old image")
    before = _snapshot(folder)
    proc = _cli("capture", "seed=1", f"hydra.run.dir={folder}")
    _one_error_line(proc, f"{folder} holds a capture already (capture.json); add --overwrite")
    assert _snapshot(folder) == before


def test_overwrite_removes_the_old_capture_before_the_new_is_written(tmp_path):
    pytest.importorskip("fgs_recorded")
    from fgs_recorded.command import _refuse_existing

    (tmp_path / "rgb").mkdir()
    (tmp_path / "rgb" / "cam9.png").write_bytes(b"old")
    (tmp_path / "capture.json").write_text("{}")
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(FgsError, match="--overwrite"):
        _refuse_existing(False)(None, str(tmp_path))
    _refuse_existing(True)(None, str(tmp_path))
    assert sorted(os.listdir(tmp_path)) == ["notes.txt"]  # never old and new images under one manifest


def test_the_temporaries_of_a_killed_writer_are_removed_under_the_lock(tmp_path):
    from fgs_core.app.atomic import _tmp_name, remove_stale_temporaries

    (tmp_path / "trials" / "seed_000").mkdir(parents=True)
    left = [_tmp_name(str(tmp_path / "summary.json"), False), _tmp_name(str(tmp_path / "trials" / "seed_000" / "after.png"), True)]
    for fd, _ in left:
        os.close(fd)
    (tmp_path / "mine.tmp").write_text("a person's file")
    assert sorted(remove_stale_temporaries(str(tmp_path))) == sorted(p for _, p in left)
    assert [p.name for p in tmp_path.rglob("*") if p.is_file()] == ["mine.tmp"]
