"""``fgs export``: the executed trials of benchmark runs as a robot-learning dataset.

Imported by ``plugin.py`` when ``fgs`` starts, so it imports nothing heavy at module level
(pyarrow is imported by ``fgs_lerobot.export`` when the dataset is written).
"""

from __future__ import annotations

import argparse

from fgs_core.hookspecs import Command

HELP = "Write the executed trials of benchmark runs as a robot-learning dataset (lerobot: the LeRobot v3.0 format)."


def _add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.epilog = (
        "One episode per executed trial: the planned joint trajectory sampled at --fps (observation.state, action), "
        "the evaluation camera's images before and after the motion, the instruction as the task, success per episode "
        "and next.success on its last frame. Trials that did not execute are counted and left out. docs/datasets.md says more."
    )
    ap.add_argument("format", choices=["lerobot"], help="the dataset format")
    ap.add_argument("dirs", nargs="+", metavar="DIR", help="bench, merged or run directories (searched for results.jsonl and episode.json)")
    ap.add_argument("--out", required=True, help="a new or empty folder for the dataset (LeRobotDataset(repo_id, root=OUT) opens it)")
    ap.add_argument("--fps", type=int, default=30, help="frames per second at which the trajectory is sampled (default 30)")
    ap.add_argument("--no-images", action="store_true", help="leave the camera images out")


def _run(args: argparse.Namespace) -> None:
    from fgs_lerobot.export import export_lerobot

    done = export_lerobot(args.dirs, args.out, fps=args.fps, images=not args.no_images)
    for note in done["notes"]:
        print(f"note: {note}")
    skipped = sum(done["skipped"].values())
    why = f" ({', '.join(f'{k}: {v}' for k, v in sorted(done['skipped'].items()))})" if skipped else ""
    print(f"wrote {done['episodes']} episode(s), {done['frames']} frames at {done['fps']} fps, {done['tasks']} task(s), "
          f"{'with' if done['images'] else 'without'} camera images, to {done['out']}; "
          f"left out {skipped} of {done['trials']} trial(s) that did not execute{why}")


EXPORT = Command(name="export", help=HELP, run=_run, add_arguments=_add_arguments)
