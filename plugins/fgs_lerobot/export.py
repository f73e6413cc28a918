"""``fgs export lerobot``: the executed trials of benchmark runs as a LeRobot dataset (v3.0).

LeRobot's dataset layout (codebase version ``v3.0``), as written here::

    meta/info.json                           codebase_version, fps, features (dtype, shape, names), totals, paths
    meta/stats.json                          min, max, mean, std, count, q01..q99 of every numeric feature and image
    meta/tasks.parquet                       one row per distinct instruction: index = the task string, column task_index
    meta/episodes/chunk-000/file-000.parquet one row per episode: length, tasks, where its frames are, success, provenance
    data/chunk-000/file-000.parquet          one row per frame (a new file past data_files_size_in_mb)

One LeRobot episode per executed trial (its plan was ``ok`` and the env ran it). Its frames
sample the planner's joint trajectory (``trajectory.json``, the whole plan on one clock; a
guarded probe that the env skipped is cut out, ``as_executed``) at ``fps``: frame ``k`` is at
``k / fps`` s, the joints interpolated linearly between the plan's samples, the last frame at
the plan's end pose. Per frame:

* ``observation.state``: the planned joint positions (rad) and the gripper command (0 open,
  1 closed) at the frame's time;
* ``action``: the next frame's ``observation.state`` (the commanded target; the last frame's
  is its own);
* ``observation.images.eval``: the evaluation camera's image (``before.png``, ``after.png``):
  the env records it before the motion and after it, not during, so every frame but the last
  carries the image taken before the motion and the last frame the image taken after it;
* ``next.done`` (true on the last frame), ``next.success`` and ``next.reward`` (true / 1.0 on
  the last frame of a successful trial, measured by the env);
* ``timestamp``, ``frame_index``, ``episode_index``, ``index``, ``task_index`` (LeRobot's own).

The instruction is the episode's task. The episode table adds ``success`` and where the
episode came from (``fgs_task``, ``seed``, ``variant``, ``config_digest``, ``failure_reason``,
``forecast_error_cm``, ``guarded_probe``, ``source``: the trial folder, relative to the dataset's).

pyarrow and pandas are imported inside the functions that write (``forecast-gs[dataset]``).
"""

from __future__ import annotations

import glob
import io
import json
import math
import os
import shutil
from dataclasses import dataclass
from typing import Any

import numpy as np

from fgs_core.app.atomic import output_error, write_json
from fgs_core.app.bench import RESULTS, read_results
from fgs_core.app.records import record_problem
from fgs_core.errors import ConfigError, FgsError
from fgs_core.safe_text import printable

__all__ = ["CODEBASE_VERSION", "DATASET_EXTRA", "Trial", "find_trials", "executed", "as_executed", "episode_frames", "export_lerobot"]

CODEBASE_VERSION = "v3.0"
DATASET_EXTRA = "pip install 'forecast-gs[dataset]'"
CAMERA = "observation.images.eval"
CHUNKS_SIZE = 1000  # files per chunk folder, LeRobot's default
DATA_FILES_SIZE_IN_MB = 100  # a data file is closed past this size, LeRobot's default
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)


@dataclass
class Trial:
    """One trial found under the directories given: its record (an ``episode.json`` or a
    ``results.jsonl`` line), its folder (absolute) and the run directory that holds its config."""

    record: dict
    trial_dir: str
    run_dir: str

    @property
    def label(self) -> str:
        return f"{self.record.get('task', '?')} seed {self.record.get('seed', '?')} ({self.trial_dir})"


def find_trials(dirs: list[str]) -> list[Trial]:
    """Every trial under ``dirs``: the records of each ``results.jsonl`` (``fgs bench``, ``fgs
    merge``; a trial's folder is its record's ``trial_dir``), then each ``episode.json`` that is
    no trial of those (``fgs run``, ``fgs run -m``). A trial reached twice (a merged directory and
    its shards) counts once. Ordered by task, variant, seed."""
    found: dict[str, Trial] = {}
    for d in dirs:
        if not os.path.isdir(d):
            raise ConfigError(f"{d}: no such directory; give the directories that fgs bench, fgs merge or fgs run wrote")
        for path in sorted(glob.glob(os.path.join(d, "**", RESULTS), recursive=True)):
            run_dir = os.path.dirname(path)
            for rec in read_results(path):
                rel = rec.get("trial_dir")
                trial_dir = os.path.realpath(os.path.join(run_dir, rel)) if rel else ""
                key = trial_dir or f"{os.path.realpath(path)}#{rec.get('seed')}"
                found.setdefault(key, Trial(rec, trial_dir, _config_dir(trial_dir, run_dir)))
    for d in dirs:
        for path in sorted(glob.glob(os.path.join(d, "**", "episode.json"), recursive=True)):
            trial_dir = os.path.realpath(os.path.dirname(path))
            if trial_dir in found:
                continue
            try:
                with open(path, "rb") as f:
                    rec = json.loads(f.read().decode("utf-8"))
            except (OSError, ValueError) as exc:
                raise ConfigError(f"{printable(path)}: not a readable episode record ({printable(exc)}); remove it or rerun that trial") from None
            problem = record_problem(rec)
            if problem is not None:
                raise ConfigError(f"{printable(path)}: not an episode record ({problem}); remove it or rerun that trial")
            found[trial_dir] = Trial(rec, trial_dir, trial_dir)
    return sorted(found.values(), key=lambda t: (str(t.record.get("task", "")), str(t.record.get("variant", "")), int(t.record.get("seed", 0)), t.trial_dir))


def _config_dir(trial_dir: str, run_dir: str) -> str:
    """The run directory whose ``.hydra/config.yaml`` configured the trial: the bench directory
    above ``trials/seed_NNN`` (a merged record points back into its shard), else ``run_dir``."""
    if trial_dir and os.path.basename(os.path.dirname(trial_dir)) == "trials":
        return os.path.dirname(os.path.dirname(trial_dir))
    return run_dir


def executed(record: dict) -> bool:
    """Whether the trial's plan ran on the env: the plan's status is ``ok``, the episode did not
    end in an error, and the env did not report that it ran nothing (``outcome_details.executed``
    false: a recorded capture has no arm to run the plan on). Every record has an
    ``execution`` timing, run or not, so the timings say nothing about it."""
    plan = record.get("plan") or {}
    details = record.get("outcome_details") or {}
    return plan.get("status") == "ok" and record.get("failure_reason") != "error" and details.get("executed", True) is True


def _not_executed_reason(record: dict) -> str:
    """Why ``executed(record)`` is false, as the export's summary counts it."""
    plan = record.get("plan") or {}
    if plan.get("status") == "ok" and record.get("failure_reason") != "error":
        return "not_executed"  # planned, but the env ran nothing (a recorded capture)
    return record.get("failure_reason") or f"plan {plan.get('status', 'not_planned')}"


def _robot_type(trial: Trial) -> str | None:
    path = os.path.join(trial.run_dir, ".hydra", "config.yaml")
    if not os.path.isfile(path):
        return None
    from omegaconf import OmegaConf

    try:
        robot = OmegaConf.to_container(OmegaConf.load(path)).get("robot") or {}
    except Exception:  # a config we cannot read names no robot; the export does not need it
        return None
    name = robot.get("name") if isinstance(robot, dict) else None
    return str(name) if name else None


def _read_trajectory(trial: Trial) -> dict:
    from fgs_core.app.trajectory import read_trajectory

    name = (trial.record.get("files") or {}).get("trajectory_json", "trajectory.json")
    path = os.path.join(trial.trial_dir, name)
    if not trial.trial_dir or not os.path.isfile(path):
        where = path if trial.trial_dir else "(its record names no trial_dir)"
        raise ConfigError(f"{trial.label} executed a plan but its trajectory file is missing: {where}; "
                          "rerun that trial (fgs bench resumes) or leave its directory out")
    try:
        traj = read_trajectory(path)
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError(f"{path}: not a trajectory written by fgs ({exc}); rerun that trial") from None
    n = len(traj["times"])
    if n == 0 or traj["positions"].shape != (n, len(traj["joint_names"])) or len(traj.get("gripper", [])) != n:
        raise ConfigError(f"{path}: times, positions and gripper do not have one row per sample; rerun that trial")
    if np.any(np.diff(traj["times"]) < 0):
        raise ConfigError(f"{path}: its times go backwards; rerun that trial")
    return traj


def as_executed(traj: dict, record: dict) -> tuple[dict, str]:
    """The trajectory the env played, from the plan's and the env's record: a guarded probe
    (``until_contact_segments``) that the env skipped (its event ``probe_skipped``: the grasp
    was made already) is cut out, and the samples after it move earlier by its duration (the
    probe ends where it starts, so the motion stays continuous). Returns the trajectory and what
    happened to the probe: ``none`` (the plan has none), ``skipped`` (cut), ``contact`` (the env
    turned back at contact, earlier than the plan: kept as planned) or ``played``."""
    guarded = list(traj.get("until_contact_segments") or [])
    if not guarded:
        return traj, "none"
    events = (record.get("outcome_details") or {}).get("events") or []
    skipped = {e.get("segment") for e in events if e.get("event") == "probe_skipped"}
    contact = {e.get("segment") for e in events if e.get("event") == "probe_contact"}
    segs = list(traj["segments"])
    keep = np.ones(len(segs), dtype=bool)
    times = np.asarray(traj["times"], dtype=float).copy()
    for name in guarded:
        idx = np.flatnonzero(np.array([s == name for s in segs]))
        if name not in skipped or not len(idx) or idx[-1] - idx[0] + 1 != len(idx):
            continue  # not skipped, or a name shared by segments apart: left as planned
        before = times[idx[0] - 1] if idx[0] > 0 else times[idx[0]]
        times[idx[-1] + 1:] -= times[idx[-1]] - before
        keep[idx] = False
    if keep.all():
        return traj, "contact" if contact & set(guarded) else "played"
    out = dict(traj)
    out["times"] = times[keep]
    for k in ("positions", "velocities"):
        out[k] = np.asarray(traj[k])[keep]
    out["segments"] = [s for s, k in zip(segs, keep) if k]
    out["gripper"] = [g for g, k in zip(traj["gripper"], keep) if k]
    return out, "contact" if contact & set(guarded) else "skipped"


def episode_frames(traj: dict, fps: int) -> dict[str, np.ndarray]:
    """The trajectory sampled at ``fps``: ``timestamp`` (k / fps, s), ``state`` (joint positions
    at min(k / fps, end), rad, then the gripper command, 0 open / 1 closed, of the latest sample
    at or before that time) and ``action`` (the next frame's state; the last frame's own). The
    last frame is the first at or past the plan's end."""
    t = np.asarray(traj["times"], dtype=float) - float(traj["times"][0])
    q = np.asarray(traj["positions"], dtype=float)
    grip = np.array([1.0 if g == "closed" else 0.0 for g in traj["gripper"]])
    end = float(t[-1])
    n = int(math.floor(end * fps + 1e-9)) + 1
    if (n - 1) / fps < end - 1e-9:
        n += 1
    ts = np.arange(n) / fps
    at = np.minimum(ts, end)
    joints = np.stack([np.interp(at, t, q[:, j]) for j in range(q.shape[1])], axis=1) if len(t) > 1 else np.repeat(q[:1], n, axis=0)
    g = grip[np.clip(np.searchsorted(t, at, side="right") - 1, 0, len(t) - 1)]
    state = np.concatenate([joints, g[:, None]], axis=1)
    action = np.concatenate([state[1:], state[-1:]], axis=0)
    return {"timestamp": ts, "state": state, "action": action}


def _png(path: str) -> tuple[bytes, tuple[int, int, int]]:
    """The image at ``path`` as RGB PNG bytes, and its shape (H, W, 3)."""
    from PIL import Image

    with open(path, "rb") as f:
        data = f.read()
    with Image.open(io.BytesIO(data)) as im:
        w, h = im.size
        if im.mode != "RGB":  # LeRobot decodes to RGB; keep the bytes an RGB PNG
            buf = io.BytesIO()
            im.convert("RGB").save(buf, format="PNG")
            data = buf.getvalue()
    return data, (h, w, 3)


def _histogram(data: bytes) -> np.ndarray:
    """(3, 256): how many pixels of the PNG ``data`` take each 8-bit value, per colour channel."""
    from PIL import Image

    with Image.open(io.BytesIO(data)) as im:
        px = np.asarray(im.convert("RGB"), dtype=np.uint8).reshape(-1, 3)
    return np.stack([np.bincount(px[:, c], minlength=256) for c in range(3)])


def _stats(values: np.ndarray) -> dict[str, list]:
    """LeRobot's per-feature statistics over axis 0 of ``values`` (frames)."""
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        v = v[:, None]
    out = {"min": v.min(0), "max": v.max(0), "mean": v.mean(0), "std": v.std(0), "count": np.array([len(v)])}
    for q in QUANTILES:
        out[f"q{int(round(q * 100)):02d}"] = np.quantile(v, q, axis=0)
    return {k: np.asarray(x).tolist() for k, x in out.items()}


def _image_stats(images: list[tuple[bytes, int]]) -> dict[str, list]:
    """Per-channel statistics (shape (3, 1, 1), values in [0, 1]) over every frame's pixels,
    each distinct image (PNG bytes) weighted by the number of frames that carry it; exact, from
    the 8-bit histograms."""
    hist = sum(_histogram(b).astype(np.float64) * n for b, n in images)
    levels = np.arange(256) / 255.0
    total = hist.sum(axis=1)
    mean = hist @ levels / total
    std = np.sqrt(np.maximum(hist @ levels ** 2 / total - mean ** 2, 0.0))
    cum = np.cumsum(hist, axis=1) / total[:, None]
    present = hist > 0
    out = {"min": levels[present.argmax(axis=1)], "max": levels[255 - present[:, ::-1].argmax(axis=1)], "mean": mean, "std": std}
    for q in QUANTILES:
        out[f"q{int(round(q * 100)):02d}"] = levels[np.array([np.searchsorted(cum[c], q) for c in range(3)])]
    stats = {k: np.asarray(v).reshape(3, 1, 1).tolist() for k, v in out.items()}
    stats["count"] = [int(sum(n for _, n in images))]
    return stats


def _import_arrow():
    try:
        import pandas as pd
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:
        raise ConfigError(f"fgs export lerobot writes parquet files with pyarrow and pandas: {DATASET_EXTRA} ({exc})") from None
    return pa, pq, pd


def export_lerobot(dirs: list[str], out_dir: str, fps: int = 30, images: bool = True) -> dict[str, Any]:
    """Write the executed trials under ``dirs`` as a LeRobot v3.0 dataset in ``out_dir`` (a new
    or empty folder) and return what was written: ``episodes``, ``frames``, ``fps``, ``skipped``
    (failure reason or plan status -> count of the trials that did not execute), ``images``
    (whether the camera feature is in), ``notes``. Raises ``ConfigError`` (one line: what is
    missing and what to do) for no trials, no executed trial, a missing trajectory, trials of
    different joints, or an ``out_dir`` that holds files."""
    if not isinstance(fps, int) or fps < 1:
        raise ConfigError(f"--fps {fps}: frames per second must be a whole number of at least 1")
    pa, pq, pd = _import_arrow()
    out_dir = os.path.abspath(out_dir)
    if os.path.exists(out_dir) and (not os.path.isdir(out_dir) or os.listdir(out_dir)):
        raise ConfigError(f"--out {out_dir}: {'is a file' if not os.path.isdir(out_dir) else 'holds files already'}; "
                          "give a new or empty folder")
    trials, chosen, skipped = _executed_trials(dirs)
    trajs = [_read_trajectory(t) for t in chosen]
    names = list(trajs[0]["joint_names"])
    for t, tr in zip(chosen, trajs):
        if list(tr["joint_names"]) != names:
            raise ConfigError(f"{t.label} moves joints {tr['joint_names']}, the first trial {names}: export one robot's trials at a time")
    notes: list[str] = []
    pngs, images = _camera_images(chosen, notes) if images else ([], False)
    state_names = [*names, "gripper"]
    features = _features(state_names, pngs[0][0][1] if images else None)
    schema = _data_schema(pa, len(state_names), images)

    tmp = out_dir.rstrip(os.sep) + ".partial"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        os.makedirs(os.path.join(tmp, "meta"))
    except OSError as exc:
        raise output_error(tmp, exc) from None
    try:
        data = _write_data(pa, pq, tmp, out_dir, chosen, trajs, fps, schema, pngs if images else None)
        _write_meta(pa, pq, pd, tmp, chosen, data, features, fps)
        if os.path.isdir(out_dir):
            os.rmdir(out_dir)  # empty, checked above
        os.makedirs(os.path.dirname(out_dir) or ".", exist_ok=True)
        os.replace(tmp, out_dir)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)  # the dataset is written whole (renamed into place at the end) or not at all
        if isinstance(exc, OSError) and not isinstance(exc, FgsError):
            raise output_error(getattr(exc, "filename", None) or out_dir, exc) from None
        raise
    return {"episodes": len(data.episodes), "frames": data.total, "fps": fps, "trials": len(trials), "skipped": skipped,
            "images": images, "tasks": len(data.tasks), "notes": notes, "out": out_dir}


def _executed_trials(dirs: list[str]) -> tuple[list[Trial], list[Trial], dict[str, int]]:
    """The trials under ``dirs``, those that executed a plan, and why the others did not
    (reason -> count); ``ConfigError`` when there is none of either."""
    trials = find_trials(dirs)
    if not trials:
        raise ConfigError(f"no {RESULTS} or episode.json under {', '.join(dirs)}; give the directories that fgs bench, fgs merge or fgs run wrote")
    chosen = [t for t in trials if executed(t.record)]
    skipped: dict[str, int] = {}
    for t in trials:
        if not executed(t.record):
            why = _not_executed_reason(t.record)
            skipped[why] = skipped.get(why, 0) + 1
    if not chosen:
        why = ", ".join(f"{k}: {v}" for k, v in sorted(skipped.items()))
        raise ConfigError(f"none of the {len(trials)} trial(s) under {', '.join(dirs)} executed a plan ({why}); "
                          "a LeRobot episode needs an executed joint trajectory: export a benchmark whose trials planned and ran")
    return trials, chosen, skipped


def _camera_images(chosen: list[Trial], notes: list[str]) -> tuple[list, bool]:
    """Each trial's (before, after) PNG as (bytes, shape) pairs, and whether they go in: not
    when a trial has none or their sizes differ (then a note in ``notes`` says so)."""
    pngs: list[tuple[tuple[bytes, tuple], tuple[bytes, tuple]] | None] = []
    for t in chosen:
        files = t.record.get("files") or {}
        paths = [os.path.join(t.trial_dir, files.get(k, f"{k}.png")) for k in ("before", "after")]
        pngs.append(tuple(_png(p) for p in paths) if all(os.path.isfile(p) for p in paths) else None)
    missing = sum(p is None for p in pngs)
    if missing:
        notes.append(f"no camera images: {missing} of {len(chosen)} trial(s) have no before.png/after.png (run them with save_images=true)")
        return pngs, False
    shapes = {s for pair in pngs for _, s in pair}
    if len(shapes) > 1:
        notes.append(f"no camera images: the trials' images differ in size ({sorted(shapes)})")
        return pngs, False
    return pngs, True


def _features(state_names: list[str], image_shape: tuple | None) -> dict[str, dict]:
    """``info.json``'s features: state and action per joint and the gripper, the camera when
    ``image_shape`` is given, then LeRobot's per-frame bookkeeping."""
    features: dict[str, dict] = {
        "observation.state": {"dtype": "float32", "shape": [len(state_names)], "names": state_names},
        "action": {"dtype": "float32", "shape": [len(state_names)], "names": state_names},
    }
    if image_shape is not None:
        features[CAMERA] = {"dtype": "image", "shape": list(image_shape), "names": ["height", "width", "channel"]}
    features.update({
        "next.done": {"dtype": "bool", "shape": [1], "names": None},
        "next.success": {"dtype": "bool", "shape": [1], "names": None},
        "next.reward": {"dtype": "float32", "shape": [1], "names": None},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    })
    return features


def _image_type(pa):
    return pa.struct([("bytes", pa.binary()), ("path", pa.string())])


def _data_schema(pa, width: int, images: bool):
    """The parquet schema of the data files."""
    return pa.schema([
        ("observation.state", pa.list_(pa.float32(), width)),
        ("action", pa.list_(pa.float32(), width)),
        *([(CAMERA, _image_type(pa))] if images else []),
        ("next.done", pa.bool_()), ("next.success", pa.bool_()), ("next.reward", pa.float32()),
        ("timestamp", pa.float32()), ("frame_index", pa.int64()), ("episode_index", pa.int64()),
        ("index", pa.int64()), ("task_index", pa.int64()),
    ])


@dataclass
class _Written:
    """What ``_write_data`` wrote: the instructions' task indices, one row of
    ``meta/episodes`` per episode, every numeric column's values per episode (for the
    statistics), the images with how many frames show each, and the number of frames."""

    tasks: dict[str, int]
    episodes: list[dict]
    columns: dict[str, list]
    image_use: list[tuple[bytes, int]]
    total: int


_NUMERIC = ("observation.state", "action", "next.done", "next.success", "next.reward", "timestamp", "frame_index", "episode_index",
            "index", "task_index")


def _write_data(pa, pq, tmp: str, out_dir: str, chosen: list[Trial], trajs: list[dict], fps: int, schema, pngs: list | None) -> _Written:
    """The episodes' frames into ``tmp``'s data files, a new file past
    ``DATA_FILES_SIZE_IN_MB`` and a new chunk folder every ``CHUNKS_SIZE`` files."""
    width = schema.field("observation.state").type.list_size
    out = _Written(tasks={}, episodes=[], columns={k: [] for k in _NUMERIC}, image_use=[], total=0)
    chunk, file, written, writer = 0, 0, 0, None
    try:
        for ep, (t, tr) in enumerate(zip(chosen, trajs)):
            tr, probe = as_executed(tr, t.record)
            fr = episode_frames(tr, fps)
            n = len(fr["timestamp"])
            instruction = str(t.record.get("instruction") or "")
            task_index = out.tasks.setdefault(instruction, len(out.tasks))
            success = bool(t.record.get("success"))
            last = np.arange(n) == n - 1
            total = out.total
            cols = {
                "observation.state": fr["state"].astype(np.float32), "action": fr["action"].astype(np.float32),
                "next.done": last, "next.success": last & success, "next.reward": (last & success).astype(np.float32),
                "timestamp": fr["timestamp"].astype(np.float32), "frame_index": np.arange(n, dtype=np.int64),
                "episode_index": np.full(n, ep, dtype=np.int64), "index": np.arange(total, total + n, dtype=np.int64),
                "task_index": np.full(n, task_index, dtype=np.int64),
            }
            for k, v in cols.items():
                out.columns[k].append(v)
            arrays = [pa.FixedSizeListArray.from_arrays(pa.array(cols[k].ravel(), pa.float32()), width) for k in ("observation.state", "action")]
            if pngs is not None:
                (before, _), (after, _) = pngs[ep]
                arrays.append(pa.array([{"bytes": after if k == n - 1 else before, "path": None} for k in range(n)], _image_type(pa)))
                out.image_use += [(before, n - 1), (after, 1)] if n > 1 else [(after, 1)]
            arrays += [pa.array(cols[k]) for k in ("next.done", "next.success", "next.reward", "timestamp", "frame_index", "episode_index", "index", "task_index")]
            table = pa.Table.from_arrays(arrays, schema=schema)
            if writer is not None and written + table.nbytes > DATA_FILES_SIZE_IN_MB * 1024 * 1024:
                writer.close()
                writer, written = None, 0
                file += 1
                if file == CHUNKS_SIZE:
                    chunk, file = chunk + 1, 0
            if writer is None:
                path = os.path.join(tmp, DATA_PATH.format(chunk_index=chunk, file_index=file))
                os.makedirs(os.path.dirname(path), exist_ok=True)
                writer = pq.ParquetWriter(path, schema, compression="snappy")
            writer.write_table(table)
            written += table.nbytes
            rec = t.record
            out.episodes.append({
                "episode_index": ep, "tasks": [instruction], "length": n,
                "data/chunk_index": chunk, "data/file_index": file,
                "dataset_from_index": total, "dataset_to_index": total + n,
                "meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                "success": success, "fgs_task": str(rec.get("task", "")), "seed": int(rec.get("seed", 0)),
                "variant": str(rec.get("variant", "")), "config_digest": rec.get("config_digest"),
                "failure_reason": rec.get("failure_reason"), "forecast_error_cm": rec.get("forecast_error_cm"),
                "guarded_probe": probe, "source": os.path.relpath(t.trial_dir, out_dir) if t.trial_dir else None,
            })
            out.total = total + n
    finally:
        if writer is not None:
            writer.close()
    return out


def _write_meta(pa, pq, pd, tmp: str, chosen: list[Trial], data: _Written, features: dict, fps: int) -> None:
    """``meta/``: the episodes, the tasks, ``info.json`` and ``stats.json``."""
    ep_schema = pa.schema([
        ("episode_index", pa.int64()), ("tasks", pa.list_(pa.string())), ("length", pa.int64()),
        ("data/chunk_index", pa.int64()), ("data/file_index", pa.int64()),
        ("dataset_from_index", pa.int64()), ("dataset_to_index", pa.int64()),
        ("meta/episodes/chunk_index", pa.int64()), ("meta/episodes/file_index", pa.int64()),
        ("success", pa.bool_()), ("fgs_task", pa.string()), ("seed", pa.int64()), ("variant", pa.string()),
        ("config_digest", pa.string()), ("failure_reason", pa.string()), ("forecast_error_cm", pa.float64()),
        ("guarded_probe", pa.string()), ("source", pa.string()),
    ])
    ep_path = os.path.join(tmp, EPISODES_PATH.format(chunk_index=0, file_index=0))
    os.makedirs(os.path.dirname(ep_path))
    pq.write_table(pa.Table.from_pylist(data.episodes, schema=ep_schema), ep_path, compression="snappy")
    tasks = data.tasks
    pd.DataFrame({"task_index": list(tasks.values())}, index=pd.Index(list(tasks), name="task")).to_parquet(os.path.join(tmp, "meta", "tasks.parquet"))

    stacked = {k: np.concatenate(v) for k, v in data.columns.items()}
    stats = {k: _stats(v) for k, v in stacked.items()}
    if CAMERA in features:
        stats[CAMERA] = _image_stats(data.image_use)
    robots = {_robot_type(t) for t in chosen}
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robots.pop() if len(robots) == 1 else None,
        "total_episodes": len(data.episodes), "total_frames": data.total, "total_tasks": len(tasks),
        "chunks_size": CHUNKS_SIZE, "data_files_size_in_mb": DATA_FILES_SIZE_IN_MB, "video_files_size_in_mb": 200,
        "fps": fps, "splits": {"train": f"0:{len(data.episodes)}"},
        "data_path": DATA_PATH, "video_path": None,
        "features": features,
    }
    write_json(os.path.join(tmp, "meta", "info.json"), info, indent=2)
    write_json(os.path.join(tmp, "meta", "stats.json"), stats, indent=1)
