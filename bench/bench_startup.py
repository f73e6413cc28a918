"""Benchmark: how long ``fgs run`` takes before its first stage, and what it imports by then.

    python bench/bench_startup.py                              # fgs run task=apple_to_bowl seed=0, 3 runs
    python bench/bench_startup.py --runs 1 --importtime        # also the slowest imports before the first stage
    python bench/bench_startup.py --first-stage-only           # start-up only: each run stops at its first stage
    python bench/bench_startup.py -- task=sponge_to_tray representation=pointcloud

Each run starts ``fgs run`` in a fresh process (the overrides after ``--`` are passed on) with
this file loaded as a plugin (``FGS_PLUGINS``): its episode wrapper notes the wall-clock time at
which the episode's first stage starts and which heavy modules (torch, open3d, pybullet,
pinocchio, placo, ompl, fcl, trimesh, sentence_transformers, transformers, viser) are imported
by then. The start-up time is from starting the process to the first stage: the interpreter,
the imports, plugin discovery, composing the config and building the components. The stage
timings are the episode's own (``timings_s`` of its ``episode.json``). Wall-clock times on a
machine shared with other work are upper bounds: the load average is printed beside them, and
the CPU time the process used by its first stage (all its threads) is less sensitive to it.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pluggy

HEAVY = ("torch", "open3d", "pybullet", "pinocchio", "placo", "ompl", "fcl", "trimesh", "sentence_transformers", "transformers", "viser")
PROBE_ENV = "FGS_STARTUP_PROBE"  # the JSON file the probe writes (set by main for the child)
EXIT_ENV = "FGS_STARTUP_PROBE_EXIT"  # "1": the child stops at its first stage (--first-stage-only)
MARKER = "fgs-startup-probe: first stage"

hookimpl = pluggy.HookimplMarker("fgs")  # the project's marker (fgs_core.hookimpl), without importing fgs_core here


@hookimpl(wrapper=True)
def fgs_run_episode(config, seed, run):
    """In the child: note when the first stage starts, and which heavy modules are loaded."""
    path = os.environ.get(PROBE_ENV)
    if path and not os.path.exists(path):  # the first episode of the process only
        record = {"first_stage_time": time.time(), "cpu_s": time.process_time(), "heavy_loaded": [m for m in HEAVY if m in sys.modules]}
        with open(path, "w") as f:
            json.dump(record, f)
        print(MARKER, file=sys.stderr, flush=True)  # splits -X importtime's output
        if os.environ.get(EXIT_ENV) == "1":
            os._exit(0)
    return (yield)


def _fgs_command() -> list[str]:
    script = Path(sys.executable).with_name("fgs")
    if script.exists():
        return [sys.executable, str(script)]
    found = shutil.which("fgs")
    return [sys.executable, found] if found else [sys.executable, "-m", "fgs_core.app.cli"]


def _slowest_imports(stderr: str, top: int) -> list[tuple[str, float]]:
    """The ``top`` top-level imports (cumulative seconds) of ``-X importtime`` output before the marker."""
    rows = []
    for line in stderr.split(MARKER)[0].splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        parts = line[len("import time:"):].split("|")
        try:
            cumulative = int(parts[1])
        except ValueError:  # the header line
            continue
        name = parts[2]
        if len(name) - len(name.lstrip()) == 1:  # one space of indent: imported by our code, not by another module
            rows.append((name.strip(), cumulative / 1e6))
    return sorted(rows, key=lambda r: -r[1])[:top]


def run_once(overrides: list[str], importtime: bool = False, top: int = 12, first_stage_only: bool = False) -> dict:
    """One ``fgs run``: start-up seconds, the episode's stage timings (unless
    ``first_stage_only``: the process stops where its first stage would start) and what was
    loaded by then."""
    with tempfile.TemporaryDirectory(prefix="fgs-startup-") as tmp:
        probe = os.path.join(tmp, "probe.json")
        run_dir = os.path.join(tmp, "run")
        env = dict(os.environ)
        here = str(Path(__file__).resolve().parent)
        env["PYTHONPATH"] = here + os.pathsep + env.get("PYTHONPATH", "") if env.get("PYTHONPATH") else here
        env["FGS_PLUGINS"] = ",".join(m for m in [env.get("FGS_PLUGINS", ""), Path(__file__).stem] if m)
        env[PROBE_ENV] = probe
        env[EXIT_ENV] = "1" if first_stage_only else "0"
        cmd = _fgs_command()
        if importtime:
            cmd = [cmd[0], "-X", "importtime"] + cmd[1:]
        cmd += ["run", *overrides, f"hydra.run.dir={run_dir}", "save_images=false", "save_scene=false"]
        t0 = time.time()
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        wall = time.time() - t0
        if proc.returncode != 0 or not os.path.exists(probe):
            raise SystemExit(f"fgs run failed (exit {proc.returncode}): {proc.stderr.strip()[-2000:]}")
        with open(probe) as f:
            rec = json.load(f)
        episode = {"timings_s": {}, "success": None}
        if not first_stage_only:
            with open(os.path.join(run_dir, "episode.json")) as f:
                episode = json.load(f)
    out = {
        "startup_s": rec["first_stage_time"] - t0,
        "startup_cpu_s": rec["cpu_s"],
        "process_s": wall,
        "heavy_loaded_before_first_stage": rec["heavy_loaded"],
        "timings_s": episode["timings_s"],
        "success": episode["success"],
    }
    if importtime:
        out["slowest_imports_before_first_stage"] = _slowest_imports(proc.stderr, top)
    return out


def _load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:  # pragma: no cover - not on every platform
        return "n/a"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3, help="fresh processes to time (the median is reported)")
    ap.add_argument("--importtime", action="store_true", help="run the first one under python -X importtime and list the slowest imports")
    ap.add_argument("--first-stage-only", action="store_true", help="stop each run where its first stage would start (start-up only)")
    ap.add_argument("--json", default=None, help="also write the records to this file")
    ap.add_argument("overrides", nargs="*", help="fgs run overrides (after --), default task=apple_to_bowl seed=0")
    args = ap.parse_args(argv)
    overrides = args.overrides or ["task=apple_to_bowl", "seed=0"]
    print(f"fgs run {' '.join(overrides)}; load average before: {_load()}", flush=True)
    records = []
    for i in range(args.runs):
        r = run_once(overrides, importtime=args.importtime and i == 0, first_stage_only=args.first_stage_only)
        r["load_after"] = _load()
        records.append(r)
        t = r["timings_s"]
        episode = "" if args.first_stage_only else (
            f"episode {t.get('total', 0):.2f} s (representation {t.get('representation', 0):.2f} s), process {r['process_s']:.2f} s; ")
        print(f"  run {i + 1}: start-up {r['startup_s']:.2f} s (cpu {r['startup_cpu_s']:.2f} s), {episode}"
              f"heavy modules loaded before the first stage: {', '.join(r['heavy_loaded_before_first_stage']) or 'none'}; "
              f"load {r['load_after']}", flush=True)
        for name, s in r.get("slowest_imports_before_first_stage", []):
            print(f"      import {name:<40} {s:6.2f} s")
    med = statistics.median(r["startup_s"] for r in records)
    cpu = statistics.median(r["startup_cpu_s"] for r in records)
    stages = sorted({k for r in records for k in r["timings_s"]}, key=lambda k: (k == "total", k))
    print(f"\nstart-up (process start to the first stage), median of {len(records)}: {med:.2f} s wall, {cpu:.2f} s cpu")
    if not args.first_stage_only:
        print("episode stages (median s): " + ", ".join(f"{k} {statistics.median(r['timings_s'].get(k, 0.0) for r in records):.2f}" for k in stages))
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
