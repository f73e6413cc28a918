"""Kill ``fgs bench`` with SIGKILL at random moments, resume, and check nothing was lost or
counted twice.

    python bench/kill_resume.py --kills 20 --trials 3 [--out DIR] [OVERRIDES...]

A clean run writes the reference summary; then the same benchmark is started ``--kills`` times
into another folder and killed (the whole process group, SIGKILL) after a random 1 to
``--max-wait`` seconds, and finally run to the end. Checked: every line of results.jsonl is a
complete JSON record, the seeds are exactly 0..trials-1 once each, and the summary equals the
clean run's (every field but the timings). Exit status 1 on any difference. The default
overrides are fast (``representation=pointcloud save_images=false save_scene=false``).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time

FAST = ["representation=pointcloud", "save_images=false", "save_scene=false"]


def bench(out: str, trials: int, overrides: list[str]) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "fgs_core.app.cli", "bench", f"trials={trials}", f"hydra.run.dir={out}", *overrides]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def comparable(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in ("timings_s_median",)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--max-wait", type=float, default=12.0, help="the latest moment of a kill after the start (s)")
    ap.add_argument("--seed", type=int, default=0, help="of the kill moments")
    ap.add_argument("--out", default=None)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    overrides = args.overrides or FAST
    root = args.out or tempfile.mkdtemp(prefix="fgs-kill-")
    clean, killed = os.path.join(root, "clean"), os.path.join(root, "killed")
    rng = random.Random(args.seed)

    t0 = time.time()
    if bench(clean, args.trials, overrides).wait() != 0:
        print("the clean run failed")
        return 1
    print(f"clean run: {time.time() - t0:.1f} s")
    for k in range(args.kills):
        p = bench(killed, args.trials, overrides)
        wait = rng.uniform(1.0, args.max_wait)
        try:
            p.wait(timeout=wait)
            print(f"kill {k + 1}: finished before {wait:.1f} s")
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            lines = 0
            if os.path.exists(os.path.join(killed, "results.jsonl")):
                with open(os.path.join(killed, "results.jsonl"), "rb") as f:
                    lines = f.read().count(b"\n")
            print(f"kill {k + 1}: SIGKILL at {wait:.1f} s ({lines} lines written)")
    if bench(killed, args.trials, overrides).wait() != 0:
        print("the final resume failed")
        return 1
    problems = []
    seeds = []
    with open(os.path.join(killed, "results.jsonl")) as f:
        for n, line in enumerate(f, 1):
            try:
                seeds.append(json.loads(line)["seed"])
            except ValueError:
                problems.append(f"line {n} of results.jsonl is not a complete record")
    if sorted(seeds) != list(range(args.trials)):
        problems.append(f"seeds in results.jsonl: {sorted(seeds)}, expected 0..{args.trials - 1} once each")
    with open(os.path.join(clean, "summary.json")) as f:
        a = comparable(json.load(f))
    with open(os.path.join(killed, "summary.json")) as f:
        b = comparable(json.load(f))
    for key in sorted(set(a) | set(b)):
        if a.get(key) != b.get(key):
            problems.append(f"summary.{key}: clean {a.get(key)!r}, killed and resumed {b.get(key)!r}")
    leftovers = [n for n in os.listdir(killed) if n.endswith(".tmp") or n == ".fgs.lock"]
    if leftovers:
        problems.append(f"left behind: {leftovers}")
    print("\n".join(problems) if problems else f"OK: {args.kills} kills, {len(seeds)} records, summary equal to the clean run's ({root})")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
