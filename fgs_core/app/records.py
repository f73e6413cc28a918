"""The records forecast-gs reads back, checked before anything uses them.

A ``results.jsonl`` line, a ``summary.json`` and a cache file may come from another machine,
another version or a person's editor. Each is checked here, in one place, field by field
against what ``fgs bench`` writes, before ``fgs bench`` (to resume), ``fgs merge``, ``fgs
export`` or ``fgs report`` uses it:

* ``read_records(path)``: the valid trial records of a ``results.jsonl``. A line that is not
  one (not JSON, a list, a seed that is a string or missing, ...) is skipped with a warning
  that names the file, the line number and the field; a torn last line (a write cut short)
  is skipped with a note. Nothing raises for what the file holds.
* ``read_summary(path)``: a ``summary.json``, or a ``ConfigError`` naming the file and the field.
* ``read_cache_entry(path, fields)``: a cache file's object when it has the fields, else None
  (with a warning): a corrupt cache entry is a miss, never a failure.

``record_problem``, ``summary_problem``, ``trajectory_problem`` (a ``trajectory.json``) and
``episode_problem`` (an ``episode.json``'s top level, as ``fgs view`` and ``fgs export`` read
it): what is wrong with an object, or None. stdlib only.
"""

from __future__ import annotations

import json
import logging
import math
import os
from typing import Any, Callable

from fgs_core.errors import ConfigError
from fgs_core.safe_text import name_problem, printable

__all__ = ["record_problem", "summary_problem", "trajectory_problem", "episode_problem", "read_records", "scan_records", "read_summary", "read_cache_entry", "Skipped"]

log = logging.getLogger(__name__)

MAX_LINE = 16 << 20  # a line longer than this is no record fgs wrote (episode records are far smaller)


def _show(v: Any) -> str:
    s = json.dumps(v, default=str) if not isinstance(v, float) or math.isfinite(v) else str(v)
    return printable(s if len(s) <= 40 else s[:37] + "...")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _optional(check: Callable[[Any], bool]) -> Callable[[Any], bool]:
    return lambda v: v is None or check(v)


def _is_str(v: Any) -> bool:
    return isinstance(v, str)


def _is_name(v: Any) -> bool:
    """A task or variant name: it becomes a folder name (``fgs merge``), so no path in it."""
    return name_problem(v) is None


_NAME_MUST = "a name of letters, digits and _ . , = + - (no path, not starting with a dot)"


def _str_map(check: Callable[[Any], bool]) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, dict) and all(isinstance(k, str) and check(x) for k, x in v.items())


def _relative_path(v: Any) -> bool:
    return isinstance(v, str) and "\0" not in v and not os.path.isabs(v)


def _details(v: Any) -> bool:
    if not isinstance(v, dict):
        return False
    if "executed" in v and not isinstance(v["executed"], bool):
        return False
    if "measured" in v and not isinstance(v["measured"], bool):
        return False
    events = v.get("events")
    return events is None or (isinstance(events, list) and all(isinstance(e, dict) for e in events))


def _plan(v: Any) -> bool:
    return isinstance(v, dict) and isinstance(v.get("status", ""), str)


# field -> (required, check, what it must be)
_RECORD: dict[str, tuple[bool, Callable[[Any], bool], str]] = {
    "seed": (True, lambda v: _is_int(v) and v >= 0, "a whole number, 0 or more"),
    "task": (False, _is_name, _NAME_MUST),
    "success": (False, lambda v: isinstance(v, bool), "true or false"),
    "variant": (False, _optional(lambda v: v == "" or _is_name(v)), _NAME_MUST),
    "instruction": (False, _optional(_is_str), "a string"),
    "config_digest": (False, _optional(_is_str), "a string or null"),
    "failure_reason": (False, _optional(_is_str), "a string or null"),
    "forecast_error_cm": (False, _optional(_is_number), "a finite number or null"),
    "target_error_cm": (False, _optional(_is_number), "a finite number or null"),
    "timings_s": (False, _optional(_str_map(_optional(_is_number))), "an object of finite numbers"),
    "trial_dir": (False, _optional(_relative_path), "a relative path"),
    "plan": (False, _optional(_plan), "an object with a string status"),
    "outcome_details": (False, _optional(_details), "an object (executed and measured true or false, events a list of objects)"),
    "files": (False, _optional(_str_map(_is_str)), "an object of file names"),
}

_SUMMARY: dict[str, tuple[bool, Callable[[Any], bool], str]] = {
    "task": (True, _is_name, _NAME_MUST),
    "variant": (True, _is_name, _NAME_MUST),
    "trials": (True, lambda v: _is_int(v) and v >= 0, "a whole number, 0 or more"),
    "successes": (True, lambda v: _is_int(v) and v >= 0, "a whole number, 0 or more"),
    "success_rate": (False, _optional(_is_number), "a finite number"),
    "max_consecutive": (False, _optional(lambda v: _is_number(v) and v >= 0), "a finite number, 0 or more"),
    "mean_consecutive": (False, _optional(lambda v: _is_number(v) and v >= 0), "a finite number, 0 or more"),
    "position_error_cm_mean": (False, _optional(_is_number), "a finite number or null"),
    "position_error_cm_std": (False, _optional(_is_number), "a finite number or null"),
    "target_error_cm_mean": (False, _optional(_is_number), "a finite number or null"),
    "timings_s_median": (False, _optional(_str_map(_is_number)), "an object of finite numbers"),
    "failure_reasons": (False, _optional(_str_map(lambda v: _is_int(v) and v >= 0)), "an object of counts"),
    "seeds": (False, _optional(lambda v: isinstance(v, list) and all(_is_int(s) and s >= 0 for s in v)), "a list of whole numbers"),
    "config_digest": (False, _optional(_is_str), "a string or null"),
}


def _list_of(check: Callable[[Any], bool]) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, list) and all(check(x) for x in v)


def _rows(v: Any) -> bool:
    """A list of rows of finite numbers, every row as long as the first."""
    return isinstance(v, list) and all(isinstance(r, list) and all(_is_number(x) for x in r) for r in v) and len({len(r) for r in v}) <= 1


_TRAJECTORY: dict[str, tuple[bool, Callable[[Any], bool], str]] = {
    "joint_names": (True, _list_of(_is_str), "a list of joint names"),
    "times": (True, _list_of(_is_number), "a list of finite numbers (s)"),
    "positions": (True, _rows, "a list of rows of finite numbers (rad)"),
    "velocities": (True, _rows, "a list of rows of finite numbers (rad/s)"),
    "segments": (False, _optional(_list_of(_is_str)), "a list of segment names"),
    "gripper": (False, _optional(_list_of(lambda v: isinstance(v, (bool, int, float, str)))), "a list of gripper states"),
}

_EPISODE: dict[str, tuple[bool, Callable[[Any], bool], str]] = {
    "instruction": (False, _optional(_is_str), "a string"),
    "selector": (False, _optional(_is_str), "a string"),
    "selected": (False, _optional(_is_int), "a candidate index or null"),
    "task_spec": (False, _optional(lambda v: isinstance(v, dict)), "an object"),
    "scene": (False, _optional(lambda v: isinstance(v, dict) and isinstance(v.get("objects", []), list)), "an object with a list of objects"),
    "candidates": (False, _optional(_list_of(lambda v: isinstance(v, dict))), "a list of objects"),
    "plan": (False, _optional(_plan), "an object with a string status"),
    "sequence": (False, _optional(lambda v: isinstance(v, dict)), "an object"),
    "files": (False, _optional(_str_map(_is_str)), "an object of file names"),
}


def _problem(obj: Any, fields: dict, what: str) -> str | None:
    if not isinstance(obj, dict):
        return f"not {what} (a JSON {type(obj).__name__ if obj is not None else 'null'}, not an object)"
    for key, (required, check, must) in fields.items():
        if key not in obj:
            if required:
                return f"no {key!r} field"
            continue
        if not check(obj[key]):
            return f"{key!r} is {_show(obj[key])}, not {must}"
    return None


def record_problem(rec: Any) -> str | None:
    """What keeps ``rec`` from being a trial record of ``fgs bench``, or None."""
    return _problem(rec, _RECORD, "a trial record")


def summary_problem(summary: Any) -> str | None:
    """What keeps ``summary`` from being a ``summary.json`` of ``fgs bench``, or None."""
    problem = _problem(summary, _SUMMARY, "a summary")
    if problem is None and summary["successes"] > summary["trials"]:
        problem = f"'successes' is {summary['successes']}, more than its {summary['trials']} trials"
    return problem


def trajectory_problem(traj: Any) -> str | None:
    """What keeps ``traj`` from being a ``trajectory.json`` of ``fgs run``, or None: its fields'
    types, one row of positions and velocities per time, as many numbers as joints."""
    problem = _problem(traj, _TRAJECTORY, "a trajectory")
    if problem is not None:
        return problem
    n, joints = len(traj["times"]), len(traj["joint_names"])
    for key in ("positions", "velocities"):
        rows = traj[key]
        if len(rows) != n or (rows and len(rows[0]) != joints):
            return f"{key!r} is not {n} rows of {joints} numbers (one per time, one per joint)"
    return None


def episode_problem(episode: Any) -> str | None:
    """What keeps ``episode`` from being an ``episode.json`` of ``fgs run`` at its top level, or None."""
    return _problem(episode, _EPISODE, "an episode record")


class Skipped(list):
    """The lines ``scan_records`` left out, as ``(line number, why)``."""


def scan_records(path: str) -> tuple[list[dict], Skipped]:
    """The valid trial records of ``path`` in file order, and the lines left out (line number,
    why). A missing file has none. A torn last line (no newline at the end and not JSON) is
    left out as ``torn``."""
    records: list[dict] = []
    skipped = Skipped()
    if not os.path.exists(path):
        return records, skipped
    with open(path, "rb") as f:
        for number, raw in enumerate(f, start=1):
            if len(raw) > MAX_LINE:
                skipped.append((number, f"a line of {len(raw)} bytes, longer than any record"))
                continue
            line = raw.strip()
            if not line:
                continue
            try:
                rec = json.loads(line.decode("utf-8"))
            except (UnicodeDecodeError, ValueError) as exc:
                torn = not raw.endswith(b"\n")
                skipped.append((number, "torn" if torn else f"not JSON ({type(exc).__name__})"))
                continue
            problem = record_problem(rec)
            if problem is not None:
                skipped.append((number, problem))
                continue
            records.append(rec)
    return records, skipped


def read_records(path: str, warn: bool = True) -> list[dict]:
    """The valid trial records of ``path`` (``scan_records``); each line left out is a warning
    that names the file and the line (a torn last line, which a resume cuts off, says so)."""
    records, skipped = scan_records(path)
    if warn:
        for number, why in skipped:
            if why == "torn":
                log.warning("%s:%d: a torn last line (a write cut short) is left out", printable(path), number)
            else:
                why = why if why.startswith("not a trial record") else f"not a trial record: {why}"
                log.warning("%s:%d: skipped, %s", printable(path), number, why)
    return records


def read_summary(path: str) -> dict:
    """The summary in ``path``; a ``ConfigError`` naming the file and what is wrong with it."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_LINE + 1)
    except OSError as exc:
        raise ConfigError(f"{printable(path)}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_LINE:
        raise ConfigError(f"{printable(path)}: over {MAX_LINE >> 20} MB, not a summary fgs bench wrote")
    try:
        summary = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ConfigError(f"{printable(path)}: not JSON ({printable(exc)}); rerun `fgs bench` in its folder to write it again") from None
    problem = summary_problem(summary)
    if problem is not None:
        raise ConfigError(f"{printable(path)}: {problem}; rerun `fgs bench` in its folder to write it again, or leave it out")
    return summary


def read_cache_entry(path: str, fields: dict[str, type]) -> dict | None:
    """The object in the cache file ``path`` when it is JSON with ``fields`` (name -> type),
    else None with a warning (the entry is then a miss and is written again)."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_LINE + 1)
        entry = json.loads(data.decode("utf-8")) if len(data) <= MAX_LINE else None
    except (OSError, UnicodeDecodeError, ValueError):
        entry = None
    if isinstance(entry, dict) and all(isinstance(entry.get(k), t) for k, t in fields.items()):
        return entry
    log.warning("%s: a cache file that is not an entry (%s); asking again", printable(path), ", ".join(fields))
    return None
