"""Benchmark: scoring 1,000 forecast candidates, batched against one at a time.

Scores N candidates (default 1000) of "put the apple in the bowl" on the synthetic tabletop
scene (dense point clouds, like a fused RGB-D reconstruction) with the composite of
constraints + fcl + workspace + support, batched, and with a naive loop that scores one
candidate per call through the same scorer; prints both times and their ratio, each
sub-scorer's batched time, and the pybullet scorer's time per candidate.

    python bench/bench_scoring.py [--n 1000] [--repeats 3] [--pybullet 100]

Times are the best of ``--repeats`` runs (wall clock, this process, after one warm-up call
that builds the collision and physics worlds; each run computes the moved object's geometry
afresh), with the CPU time of that run beside them: on a
machine shared with other work the wall clock is an upper bound (the load average is printed).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def _forget_shared_geometry() -> None:
    """Drop the moved object's geometry that sub-scorers share (``fgs_scorers.common``), so that
    each timed run computes it, as an episode's one scoring call does."""
    from fgs_scorers import common

    if hasattr(common, "_LAST"):
        common._LAST[:] = [None] * len(common._LAST)


def _best(fn, repeats: int) -> tuple[float, float]:
    """(wall, cpu) seconds of the fastest of ``repeats`` calls."""
    best = (float("inf"), float("inf"))
    for _ in range(repeats):
        _forget_shared_geometry()
        t, c = time.perf_counter(), time.process_time()
        fn()
        best = min(best, (time.perf_counter() - t, time.process_time() - c))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1000, help="candidates to score")
    ap.add_argument("--repeats", type=int, default=3, help="best of this many runs")
    ap.add_argument("--points", type=int, default=4000, help="points per object in the scene")
    ap.add_argument("--pybullet", type=int, default=100, help="candidates for the pybullet timing (0: skip)")
    args = ap.parse_args()

    from fgs_core.testing import scenes
    from fgs_core.types import Scene, SceneObject
    from fgs_samplers.samplers import UniformSampler
    from fgs_scorers.collision import FclScorer
    from fgs_scorers.composite import CompositeScorer
    from fgs_scorers.constraints import ConstraintsScorer
    from fgs_scorers.support import SupportScorer
    from fgs_scorers.workspace import WorkspaceScorer

    base = scenes.make_tabletop_scene()
    rng = np.random.default_rng(0)
    dense = {
        "apple_0": scenes.sphere_points([0.5, 0.15, 0.04], 0.04, n=args.points, rng=rng),
        "bowl_0": scenes.bowl_points([0.5, -0.12], n=args.points, rng=rng),
        "cube_0": scenes.box_points([0.38, 0.0, 0.025], [0.05, 0.05, 0.05], n=args.points, rng=rng),
    }
    objs = [
        SceneObject(o.id, o.label, dense[o.id], np.zeros_like(dense[o.id]), np.arange(len(dense[o.id])), dict(o.label_scores), o.supports)
        for o in base.objects
    ]
    scene = Scene(objs, None, base.workspace, base.table_height)
    task = scenes.apple_in_bowl_task(scene)
    # candidates over the whole interior and its rim, so some collide, some do not
    cands = UniformSampler(inset_inside=0.0).sample(scene, task, args.n, np.random.default_rng(1))

    composite = CompositeScorer(scorers=["constraints", "fcl", "workspace", "support"])
    composite.score(scene, task, cands[:2])  # warm-up: builds the fcl world
    batched, batched_cpu = _best(lambda: composite.score(scene, task, cands), args.repeats)
    naive, _ = _best(lambda: [composite.score(scene, task, [c]) for c in cands], 1)
    feasible = sum(s.feasible for s in composite.score(scene, task, cands))

    print(f"load average: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"scene: {len(objs)} objects x {args.points} points; {args.n} candidates ({feasible} feasible)")
    print(f"composite (constraints + fcl + workspace + support), batched: {batched:.3f} s "
          f"({batched / args.n * 1e6:.0f} us a candidate; cpu {batched_cpu:.3f} s)")
    print(f"naive loop, one candidate a call:                           {naive:.3f} s")
    print(f"ratio naive / batched: {naive / batched:.1f}x")
    for sub in (ConstraintsScorer(), FclScorer(), WorkspaceScorer(), SupportScorer()):
        sub.score(scene, task, cands[:2])
        t, c = _best(lambda sub=sub: sub.score(scene, task, cands), args.repeats)
        extra = f", {sub.last_stats['fcl_calls']} fcl calls" if getattr(sub, "last_stats", None) else ""
        print(f"  {sub.name:<12} {t * 1000:7.1f} ms (cpu {c * 1000:.1f} ms{extra})")
    if args.pybullet > 0:
        from fgs_scorers.physics import PyBulletScorer

        pb = PyBulletScorer()
        sub = cands[: args.pybullet]
        pb.score(scene, task, sub[:1])
        t, _ = _best(lambda: pb.score(scene, task, sub), 1)
        print(f"pybullet scorer: {t / len(sub) * 1000:.1f} ms a candidate ({len(sub)} candidates)")
        pb.close()


if __name__ == "__main__":
    main()
