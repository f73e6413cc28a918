"""Planning benchmark on the simulated tasks: ``python -m fgs_planners.benchmark --help``.

For each trial of each task the scene is reconstructed and forecast by the configured pipeline
(the same components ``fgs run`` builds); then every planner plans the top ``--candidates``
ranked candidates. Reported per planner: status counts, the share of candidates with a
collision-free IK solution for all waypoints that got a plan, median and 90th-percentile
planning time (all waypoints, IK, collision checking and OMPL), and median IK time a waypoint.
Execution in the simulator (collisions along the executed path) is measured by ``fgs bench``.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys
import time

import numpy as np


def _compose(task: str, overrides: list[str]):
    from hydra import compose, initialize_config_module

    from fgs_core.registry import get_plugin_system, register_configs

    register_configs(get_plugin_system())
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        return compose(config_name="config", overrides=[f"task={task}", "save_images=false", *overrides])


def _scenes(task: str, seeds: list[int], overrides: list[str]):
    """Yield (seed, scene, task spec, forecast, robot state) from the configured pipeline."""
    from fgs_core.app.pipeline import build_components
    from fgs_core.types import Forecast

    cfg = _compose(task, overrides)
    c = build_components(cfg)
    try:
        for seed in seeds:
            obs = c.env.reset(seed)
            feats = [c.features.extract(f) for f in obs.frames] if c.features is not None else None
            scene = c.representation.build(obs, feats)
            spec = c.grounder.ground(c.env.instruction(seed), scene)
            cands = c.sampler.sample(scene, spec, int(cfg.num_candidates), np.random.default_rng(seed))
            yield seed, scene, spec, Forecast.rank(cands, c.scorer.score(scene, spec, cands)), obs.robot
    finally:
        c.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fgs_planners.benchmark", description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default="apple_to_bowl,cutter_to_box,sponge_to_tray")
    ap.add_argument("--trials", type=int, default=25)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--candidates", type=int, default=5, help="top-ranked candidates planned per trial")
    ap.add_argument("--planners", default="placo_ompl,placo,ompl")
    ap.add_argument("--out", default="", help="write results.json here (a directory)")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides for the scene pipeline, e.g. robot=panda")
    args = ap.parse_args(argv)

    from fgs_planners.ompl_planner import OmplPlanner, PlacoOmplPlanner
    from fgs_planners.placo_planner import PlacoPlanner

    classes = {"placo": PlacoPlanner, "ompl": OmplPlanner, "placo_ompl": PlacoOmplPlanner}
    names = [p for p in args.planners.split(",") if p]
    unknown = [p for p in names if p not in classes]
    if unknown:
        ap.error(f"unknown planner(s) {unknown}; choose from {sorted(classes)}")
    robot = None
    records: list[dict] = []
    planners: dict = {}
    seeds = list(range(args.first_seed, args.first_seed + args.trials))
    for task in args.tasks.split(","):
        if robot is None:
            from omegaconf import OmegaConf

            robot = OmegaConf.to_container(_compose(task, args.overrides).robot, resolve=True)
            planners = {n: classes[n](robot=robot) for n in names}
            judge = PlacoPlanner(robot=robot)
        for seed, scene, spec, forecast, state in _scenes(task, seeds, args.overrides):
            for rank, i in enumerate(forecast.ranking[: args.candidates]):
                cand = forecast.candidates[i]
                feas = judge.waypoints_feasible(scene, spec, cand, state)
                rec = {"task": task, "seed": seed, "rank": rank, "candidate": i, "scorer_feasible": forecast.scores[i].feasible,
                       "collision_free_ik": feas["feasible"], "plans": {}}
                for n, p in planners.items():
                    t0 = time.perf_counter()
                    plan = p.plan(scene, spec, cand, state)
                    d = plan.diagnostics
                    rec["plans"][n] = {"status": plan.status, "time_s": time.perf_counter() - t0,
                                       "waypoint_ik_ms": d.get("waypoint_ik_ms", []), "message": d.get("message", "")}
                records.append(rec)
            print(f"{task} seed {seed}: " + ", ".join(f"{n} {collections.Counter(r['plans'][n]['status'] for r in records if r['task'] == task and r['seed'] == seed)}" for n in names), file=sys.stderr, flush=True)
    lines = ["| planner | candidates | with collision-free IK | planned of those | median planning s | p90 planning s | median IK ms/waypoint | statuses |",
             "|---|---|---|---|---|---|---|---|"]
    summary = {}
    for n in names:
        st = collections.Counter(r["plans"][n]["status"] for r in records)
        cf = [r for r in records if r["collision_free_ik"]]
        ok_cf = sum(r["plans"][n]["status"] == "ok" for r in cf)
        t = [r["plans"][n]["time_s"] for r in records]
        ik = [x for r in records for x in r["plans"][n]["waypoint_ik_ms"]]
        summary[n] = {"candidates": len(records), "collision_free_ik": len(cf), "planned_of_collision_free_ik": ok_cf,
                      "rate": ok_cf / len(cf) if cf else None, "median_time_s": float(np.median(t)) if t else None,
                      "p90_time_s": float(np.percentile(t, 90)) if t else None,
                      "median_ik_ms": float(np.median(ik)) if ik else None, "statuses": dict(st)}
        s = summary[n]
        lines.append(f"| {n} | {s['candidates']} | {s['collision_free_ik']} | {ok_cf} ({100 * (s['rate'] or 0):.1f}%) | "
                     f"{s['median_time_s']:.3f} | {s['p90_time_s']:.3f} | {s['median_ik_ms']:.3f} | {dict(st)} |")
    print("\n".join(lines))
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "planning_results.json"), "w") as f:
            json.dump({"args": vars(args), "summary": summary, "records": records}, f, indent=1)
        with open(os.path.join(args.out, "planning_table.md"), "w") as f:
            f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
