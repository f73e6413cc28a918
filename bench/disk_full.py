"""Fill the disk at random points of ``fgs run`` and ``fgs bench``, and check what is left.

    python bench/disk_full.py --points 20 [--commands run,bench] [--seed 0] [--keep DIR] [OVERRIDES...]

First each command runs once with room to spare, which measures how much it writes (its
files, in 4 KiB pages). Then, ``--points`` times per command, it runs into a file system of
B bytes, B drawn uniformly between 0 and that amount, so the disk fills at a random point of
the run: while Hydra's files, the episode record, the trajectory, an image, the scene or a
line of ``results.jsonl`` is being written. The file system is a tmpfs of that size, mounted
in a user and mount namespace of its own (``unshare -rm``: no root needed where unprivileged
user namespaces are allowed; the mount vanishes with the process). Where no namespace can be
made, ``RLIMIT_FSIZE`` (``ulimit -f``) at B bytes stands in: every write past B bytes of one
file fails with EFBIG, a failure of the kernel's too, but per file rather than for the disk
(the report says which was used).

Checked at each point:

* the command ends with one line: exit status 0 and its summary line, or exit status 2 and
  one ``fgs: error: ...`` line last; no traceback, no logging error;
* every file left is complete and parseable: JSON (``episode.json`` and every
  ``results.jsonl`` line also a valid trial record, ``fgs_core.app.records``), CSV rows of equal
  length ending in a newline, PNG images that decode, PLY files that ``fgs_core.geometry.ply`` reads,
  YAML; no temporary file (``*.tmp*``) and no lock (``.fgs.lock``) is left behind.

Exit status 1 on any problem. The default overrides are the quick ones
(``representation=pointcloud num_candidates=32``; ``trials=2`` for bench).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.abspath(__file__)
PAGE = 4096
FAST = ["representation=pointcloud", "num_candidates=32"]
LOCK = ".fgs.lock"


def namespace_tmpfs_works() -> bool:
    """Whether ``unshare -rm`` can mount a tmpfs here (unprivileged user namespaces)."""
    if shutil.which("unshare") is None:
        return False
    with tempfile.TemporaryDirectory() as d:
        try:
            out = subprocess.run(["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size={PAGE} tmpfs '{d}' && touch '{d}/x'"],
                                 capture_output=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            return False
        return out.returncode == 0 and not os.path.exists(os.path.join(d, "x"))


def fgs_command(command: str, out: str, overrides: list[str]) -> list[str]:
    extra = ["trials=2"] if command == "bench" else []
    return [sys.executable, "-m", "fgs_core.app.cli", command, *extra, *overrides, f"hydra.run.dir={out}"]


def pages(root: str) -> int:
    """Bytes the files under ``root`` take on a tmpfs (each file rounded up to whole pages)."""
    total = 0
    for folder, _, files in os.walk(root):
        for f in files:
            total += math.ceil(os.path.getsize(os.path.join(folder, f)) / PAGE) * PAGE
    return total


def _inner(argv: list[str]) -> int:
    """In the namespace: mount a tmpfs of SIZE bytes at MNT, run the command, copy the tree to COPY."""
    mnt, size, copy, result = argv[:4]
    cmd = argv[5:]  # after "--"
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={max(PAGE, int(size))}", "tmpfs", mnt], check=True)
    try:
        t0 = time.time()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        shutil.copytree(mnt, copy, symlinks=True)
        with open(result, "w") as f:
            json.dump({"rc": proc.returncode, "stdout": proc.stdout, "stderr": proc.stderr, "seconds": time.time() - t0}, f)
    finally:
        subprocess.run(["umount", mnt], check=False)
    return 0


def run_point(command: str, overrides: list[str], budget: int, method: str, work: str) -> dict:
    """One run of ``command`` with ``budget`` bytes of disk; returns rc, stdout, stderr and the
    folder holding the files it left."""
    os.makedirs(work, exist_ok=True)
    copy, result = os.path.join(work, "left"), os.path.join(work, "result.json")
    if method == "tmpfs":
        mnt = os.path.join(work, "mnt")
        os.makedirs(mnt, exist_ok=True)
        cmd = fgs_command(command, os.path.join(mnt, "out"), overrides)
        subprocess.run(["unshare", "-rm", sys.executable, HERE, "--inner", mnt, str(budget), copy, result, "--", *cmd], check=True)
        with open(result) as f:
            out = json.load(f)
        shutil.rmtree(mnt, ignore_errors=True)
    else:  # RLIMIT_FSIZE: each file may hold ``budget`` bytes
        import resource

        cmd = fgs_command(command, os.path.join(copy, "out"), overrides)

        def limit() -> None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (max(1, budget), resource.RLIM_INFINITY))

        t0 = time.time()
        proc = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=limit)
        out = {"rc": proc.returncode, "stdout": proc.stdout, "stderr": proc.stderr, "seconds": time.time() - t0}
    out["left"] = os.path.join(copy, "out")
    return out


def check_output(rc: int, stdout: str, stderr: str) -> list[str]:
    """What is wrong with how the command ended (empty when it ended with one line)."""
    problems = []
    if "Traceback" in stderr or "Traceback" in stdout:
        problems.append("a traceback")
    if "Logging error" in stderr:
        problems.append("a logging error")
    errors = [line for line in stderr.splitlines() if line.startswith("fgs: error:")]
    if rc == 0:
        last = stdout.strip().splitlines()[-1] if stdout.strip() else ""
        if "wrote " not in last:
            problems.append(f"exit 0 without its summary line (last line {last[:120]!r})")
    elif rc == 2:
        last = stderr.strip().splitlines()[-1] if stderr.strip() else ""
        if not last.startswith("fgs: error:") or len(errors) != 1:
            problems.append(f"exit 2 without one error line last ({len(errors)} error lines; last {last[:160]!r})")
    else:
        problems.append(f"exit status {rc}")
    return problems


def check_file(path: str) -> str | None:
    """Why the file at ``path`` is not complete and parseable, or None."""
    from fgs_core.app.records import record_problem, summary_problem

    name = os.path.basename(path)
    if ".tmp" in name or name.endswith(".partial"):
        return "a temporary file left behind"
    if name == LOCK:
        return "the run's lock left behind"
    ext = os.path.splitext(name)[1]
    try:
        if ext == ".json":
            with open(path, encoding="utf-8") as f:
                doc = json.load(f)
            if name == "episode.json":
                return record_problem(doc)
            if name == "summary.json":
                return summary_problem(doc)
        elif ext == ".jsonl":
            with open(path, "rb") as f:
                data = f.read()
            if data and not data.endswith(b"\n"):
                return "its last line has no newline (torn)"
            for k, line in enumerate(data.decode("utf-8").splitlines(), 1):
                problem = record_problem(json.loads(line))
                if problem:
                    return f"line {k}: {problem}"
        elif ext == ".csv":
            with open(path, newline="", encoding="utf-8") as f:
                text = f.read()
            if text and not text.endswith("\n"):
                return "its last row has no newline (torn)"
            rows = list(csv.reader(text.splitlines()))
            if not rows or len({len(r) for r in rows}) != 1:
                return "rows of different lengths (torn)"
        elif ext == ".png":
            from PIL import Image

            with Image.open(path) as im:
                im.load()
        elif ext == ".ply":
            from fgs_core.geometry.ply import read_vertices

            read_vertices(path)
        elif ext == ".yaml":
            import yaml

            with open(path, encoding="utf-8") as f:
                yaml.safe_load(f)
        elif ext == ".md":
            with open(path, encoding="utf-8") as f:
                if not f.read().endswith("\n"):
                    return "no newline at its end (torn)"
        elif ext == ".npy":
            import numpy as np

            np.load(path, allow_pickle=False)
    except Exception as exc:  # noqa: BLE001 - any failure to read is the finding
        return f"does not parse ({type(exc).__name__}: {str(exc)[:120]})"
    return None


def check_tree(root: str) -> list[str]:
    """``path: why`` for every file under ``root`` that is not complete and parseable."""
    problems = []
    for folder, _, files in os.walk(root):
        for f in sorted(files):
            path = os.path.join(folder, f)
            why = check_file(path)
            if why:
                problems.append(f"{os.path.relpath(path, root)}: {why}")
    return problems


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--inner"]:
        return _inner(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=20, help="fill points per command (default 20)")
    ap.add_argument("--commands", default="run,bench", help="comma list of run, bench (default both)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the fill points")
    ap.add_argument("--keep", default=None, help="keep every point's files in this folder")
    ap.add_argument("--method", choices=["auto", "tmpfs", "fsize"], default="auto",
                    help="tmpfs in a user namespace (auto: when it works) or RLIMIT_FSIZE")
    ap.add_argument("overrides", nargs="*", help=f"fgs overrides (default {' '.join(FAST)})")
    args = ap.parse_args(argv)
    overrides = args.overrides or FAST
    method = args.method if args.method != "auto" else ("tmpfs" if namespace_tmpfs_works() else "fsize")
    rng = random.Random(args.seed)
    root = args.keep or tempfile.mkdtemp(prefix="fgs-disk-full-")
    print(f"method: {method}" + ("" if method == "tmpfs" else " (no user namespace here: a per-file size limit, EFBIG)"))
    failed = 0
    for command in [c.strip() for c in args.commands.split(",") if c.strip()]:
        ref = os.path.join(root, command, "reference")
        t0 = time.time()
        proc = subprocess.run(fgs_command(command, os.path.join(ref, "out"), overrides), capture_output=True, text=True)
        if proc.returncode != 0:
            print(f"{command}: the reference run failed (exit {proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}")
            return 1
        need = pages(os.path.join(ref, "out"))
        biggest = max(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(os.path.join(ref, "out")) for f in fs)
        span = need if method == "tmpfs" else biggest
        print(f"{command}: a complete run writes {need / 1024:.0f} KiB ({time.time() - t0:.0f} s); "
              f"{args.points} points drawn in 0..{span / 1024:.0f} KiB")
        budgets = sorted(rng.randrange(0, span) for _ in range(args.points))
        for k, budget in enumerate(budgets):
            out = run_point(command, overrides, budget, method, os.path.join(root, command, f"point_{k:02d}"))
            problems = check_output(out["rc"], out["stdout"], out["stderr"]) + check_tree(out["left"])
            last = (out["stderr"] if out["rc"] else out["stdout"]).strip().splitlines()[-1:] or [""]
            files = sum(len(fs) for _, _, fs in os.walk(out["left"]))
            print(f"  {command} B={budget / 1024:7.1f} KiB: exit {out['rc']}, {files:2d} files left, {out['seconds']:.0f} s; "
                  f"{'OK' if not problems else 'PROBLEMS'}: {last[0][:150]}")
            for p in problems:
                print(f"      {p}")
            failed += bool(problems)
    print(f"{failed} point(s) with problems" + (f"; files under {root}" if args.keep or failed else ""))
    if not args.keep and not failed:
        shutil.rmtree(root, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
