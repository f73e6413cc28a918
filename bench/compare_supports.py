"""Old vs new support surfaces on the simulated Table I tasks (a check, not a test).

The support surfaces of every object used to come from two estimators, one per
representation (``fgs_pointcloud/supports.py`` and ``support_surfaces`` in
``fgs_gaussian/scene.py``); they now come from one, ``fgs_core.geometry.supports``. This script takes
the old code from a git revision (by default the last one that has the old function), builds
each trial's scene once (``env=sim``, the default config), runs both estimators on the same
object points, and reports per task and object label how often the kind differs, how far the
heights of matching kinds are apart, how much the polygons overlap, and whether the rule
grounder grounds the trial's instruction to the same relations and references with either.

    python bench/compare_supports.py --representation pointcloud --seeds 0-24
    python bench/compare_supports.py --representation gaussian --seeds 0-24 --cache /tmp/gs_objects

``--forecast`` also samples and scores each trial with either set of supports (the default
sampler and scorer) and reports how far apart the selected placements are; ``--check`` asks
the simulator's what-if (``check_candidate``, a diagnostic) whether each would succeed.
Frames without masks (``env=sim_nomask``) go through the pipeline's detection stage first.
``--cache DIR`` keeps each trial's object points (``<task>_<seed>.npz``) so that a second run
(say, after tuning) does not fit the Gaussians again. Extra arguments are Hydra overrides.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
import types

import numpy as np

from fgs_core.app.atomic import write_json

TASKS = ("apple_to_bowl", "cutter_to_box", "sponge_to_tray")
OLD_SOURCES = {"pointcloud": ("plugins/fgs_pointcloud/supports.py", "estimate_supports"),
               "gaussian": ("plugins/fgs_gaussian/scene.py", "support_surfaces")}


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def _git(*args: str) -> str:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return subprocess.run(["git", "-C", root, *args], check=True, capture_output=True, text=True).stdout


def old_estimator(representation: str, rev: str):
    """The old estimator of ``representation`` at git revision ``rev``: points, table -> supports."""
    path, name = OLD_SOURCES[representation]
    mod = types.ModuleType(f"_old_{representation}_supports")
    exec(compile(_git("show", f"{rev}:{path}"), f"{rev}:{path}", "exec"), mod.__dict__)
    return getattr(mod, name)


def _compose(representation: str, task: str, overrides: list[str]):
    from hydra import compose, initialize_config_module

    from fgs_core.registry import get_plugin_system, register_configs

    register_configs(get_plugin_system())
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        return compose(config_name="config", overrides=[f"representation={representation}", f"task={task}", *overrides])


def _objects(cfg_overrides: list[str], representation: str, task: str, seeds: list[int], cache: str | None):
    """Yield (seed, instruction, scene) per trial: the representation's scene, or, for a trial
    held in the cache, a plain ``Scene`` of the cached objects (ids, labels, label scores,
    points; its ``query`` matches words instead of the representation's text embeddings)."""
    from fgs_core.types import Bounds, Scene, SceneObject

    c = cfg = None
    try:
        for seed in seeds:
            path = os.path.join(cache, f"{task}_{seed:03d}.npz") if cache else None
            if path and os.path.exists(path):
                d = np.load(path)
                scores = json.loads(str(d["label_scores"]))
                objs = [SceneObject(id=str(i), label=str(lab), points=d["pts_" + str(i)], colors=np.zeros_like(d["pts_" + str(i)]),
                                    indices=np.arange(len(d["pts_" + str(i)])), label_scores=scores.get(str(i), {str(lab): 1.0}))
                        for i, lab in zip(d["ids"], d["labels"])]
                ws = Bounds(np.asarray(d["workspace"][0]), np.asarray(d["workspace"][1]))
                yield seed, str(d["instruction"]), Scene(objs, None, ws, float(d["table_height"]))
                continue
            if c is None:
                from fgs_core.app.pipeline import build_components, components_until

                cfg = _compose(representation, task, cfg_overrides)
                c = build_components(cfg, components_until(cfg, "representation"))
            from fgs_core.app.pipeline import Episode

            episode = Episode(cfg, c, seed=seed)  # observe, detection (masks withheld: env=sim_nomask), representation
            result = episode.run(until="representation")
            if result.failure_reason is not None:
                raise SystemExit(f"{task} seed {seed}: {result.failure_reason}: {result.error}")
            instruction, scene = result.instruction, episode.scene
            if path:
                os.makedirs(cache, exist_ok=True)
                np.savez_compressed(
                    path, instruction=instruction, table_height=scene.table_height, ids=[o.id for o in scene.objects],
                    labels=[o.label for o in scene.objects], workspace=np.stack([scene.workspace.lower, scene.workspace.upper]),
                    label_scores=json.dumps({o.id: dict(o.label_scores) for o in scene.objects}),
                    **{"pts_" + o.id: np.asarray(o.points, dtype=float) for o in scene.objects},
                )
            yield seed, instruction, scene
    finally:
        if c is not None:
            c.close()


def _kind(supports) -> str:
    return supports[0].kind if supports else "none"


def _with_supports(scene, supports: dict, evidence: dict):
    """A shallow copy of ``scene`` whose objects carry the given supports and evidence."""
    import copy
    import dataclasses

    s = copy.copy(scene)
    s.objects = tuple(dataclasses.replace(o, supports=supports[o.id], support_evidence=evidence[o.id]) for o in scene.objects)
    return s


def _ground(grounder, instruction: str, scene):
    """The rule grounder's TaskSpec of ``instruction`` over ``scene``, or the error's message."""
    from fgs_core.errors import GroundingError

    try:
        return grounder.ground(instruction, scene)
    except GroundingError as exc:
        return f"error: {exc}"


def _relations(spec) -> list | str:
    return spec if isinstance(spec, str) else [(r.kind, r.reference) for r in spec.relations]


class _Forecaster:
    """The default sampler and scorer (and, with ``check``, the simulator's what-if) for the
    forecast a trial's scene gives with one set of supports."""

    def __init__(self, cfg, check: bool) -> None:
        from fgs_core.app.pipeline import _plain, instantiate_component

        self.k = int(cfg.num_candidates)
        self.sampler = instantiate_component(cfg, "sampler")
        self.scorer = instantiate_component(cfg, "scorer")
        self.env = instantiate_component(cfg, "env", task=_plain(cfg.task), robot=_plain(cfg.robot)) if check else None

    def __call__(self, scene, spec, seed: int) -> dict:
        from fgs_core.types import Forecast

        if isinstance(spec, str):
            return {"selected": None}
        cands = self.sampler.sample(scene, spec, self.k, np.random.default_rng(seed))
        fc = Forecast.rank(cands, self.scorer.score(scene, spec, cands))
        if not fc.feasible_ranking:
            return {"selected": None}
        c = cands[fc.feasible_ranking[0]]
        T = np.asarray(c.T, dtype=float)
        out = {"selected": c, "position": T[:3, :3] @ scene.object(spec.object_id).centroid + T[:3, 3]}
        if self.env is not None:
            self.env.reset(seed)
            out["success"] = bool(self.env.check_candidate(c)["success"])
        return out

    def close(self) -> None:
        if self.env is not None:
            self.env.close()


def _iou(a: np.ndarray, b: np.ndarray, step: float = 0.002) -> float:
    """Intersection over union of two convex polygons (rasterised on a ``step`` grid)."""
    from fgs_core.geometry.polygons import points_in_polygon

    both = np.concatenate([a, b])
    lo, hi = both.min(axis=0), both.max(axis=0)
    X, Y = np.meshgrid(np.arange(lo[0], hi[0] + step, step), np.arange(lo[1], hi[1] + step, step))
    xy = np.c_[X.ravel(), Y.ravel()]
    ia, ib = points_in_polygon(xy, a), points_in_polygon(xy, b)
    return float((ia & ib).sum() / max((ia | ib).sum(), 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--representation", choices=sorted(OLD_SOURCES), default="pointcloud")
    ap.add_argument("--tasks", default=",".join(TASKS))
    ap.add_argument("--seeds", default="0-24")
    ap.add_argument("--old-rev", default=None, help="git revision of the old estimators (default: the last one with the old function)")
    ap.add_argument("--cache", default=None, help="directory for the trials' object points")
    ap.add_argument("--tolerance-m", type=float, default=0.002)
    ap.add_argument("--json", default=None, help="write every object's comparison here")
    ap.add_argument("--forecast", action="store_true",
                    help="also sample and score each trial with either set of supports (the default sampler and scorer) and compare the selected placements")
    ap.add_argument("--check", action="store_true", help="with --forecast: the simulator's what-if (check_candidate) says whether each selected placement succeeds")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. env.depth_noise=false")
    args = ap.parse_args()

    rev = args.old_rev
    if rev is None:  # the parent of the last commit that added or removed the old function
        path, name = OLD_SOURCES[args.representation]
        changed = _git("log", "--format=%H", "-S", f"def {name}(", "--", path).split()
        rev = f"{changed[0]}^" if changed else "HEAD"
    old = old_estimator(args.representation, rev)
    from fgs_core.geometry.supports import estimate_supports
    from fgs_grounders.rule import RuleGrounder

    grounder = RuleGrounder()
    rows = []
    for task in args.tasks.split(","):
        forecaster = _Forecaster(_compose(args.representation, task, args.overrides), args.check) if args.forecast else None
        for seed, instruction, scene in _objects(args.overrides, args.representation, task, _seeds(args.seeds), args.cache):
            th = scene.table_height
            sup_old, sup_new, ev_new = {}, {}, {}
            for obj in scene.objects:
                pts = np.asarray(obj.points, dtype=float)
                o = tuple(old(pts, th))
                e = estimate_supports(pts, th)
                sup_old[obj.id], sup_new[obj.id], ev_new[obj.id] = o, e.supports, e.evidence
                rows.append({
                    "task": task, "seed": seed, "object": obj.id, "label": obj.label,
                    "old": _kind(o), "new": e.kind, "reason": e.reason,
                    "old_height": o[0].height if o else None, "new_height": e.supports[0].height if e.supports else None,
                    "polygon_iou": _iou(o[0].polygon, e.supports[0].polygon) if o and e.supports and o[0].kind == e.supports[0].kind else None,
                })
            # the old scenes carried no evidence: the grounder read an object without supports by its label
            s_old = _with_supports(scene, sup_old, {k: "unknown" for k in sup_old})
            s_new = _with_supports(scene, sup_new, ev_new)
            spec_old, spec_new = _ground(grounder, instruction, s_old), _ground(grounder, instruction, s_new)
            g_old, g_new = _relations(spec_old), _relations(spec_new)
            trial = {"task": task, "seed": seed, "grounding_old": g_old, "grounding_new": g_new}
            kinds = [(r["object"], r["old"], r["new"]) for r in rows if r.get("seed") == seed and r.get("task") == task and "object" in r]
            line = f"{task} seed {seed}: {kinds} grounding {'same' if g_old == g_new else f'DIFFERENT: {g_old} -> {g_new}'}"
            if forecaster is not None:
                f_old, f_new = forecaster(s_old, spec_old, seed), forecaster(s_new, spec_new, seed)
                if f_old["selected"] is not None and f_new["selected"] is not None:
                    trial["forecast_shift_cm"] = 100 * float(np.linalg.norm(f_old["position"] - f_new["position"]))
                    line += f"; selected placements {trial['forecast_shift_cm']:.2f} cm apart"
                for name, f in (("old", f_old), ("new", f_new)):
                    trial[f"feasible_{name}"] = f["selected"] is not None
                    if "success" in f:
                        trial[f"what_if_success_{name}"] = f["success"]
                if "success" in f_old or "success" in f_new:
                    line += f"; what-if success old {f_old.get('success')} new {f_new.get('success')}"
            rows.append(trial)
            print(line, flush=True)
        if forecaster is not None:
            forecaster.close()

    print(f"\nold: {args.representation} at {rev}; new: fgs_core.geometry.supports; tolerance {1000 * args.tolerance_m:.0f} mm")
    stats: dict = collections.defaultdict(lambda: {"n": 0, "kind_differs": 0, "height_differs": 0, "max_dh": 0.0, "unknown": 0})
    for r in rows:
        if "object" not in r:
            continue
        s = stats[(r["task"], r["label"])]
        s["n"] += 1
        new_kind = "none" if r["new"] == "unknown" else r["new"]
        s["unknown"] += r["new"] == "unknown"
        if new_kind != r["old"]:
            s["kind_differs"] += 1
        elif r["old_height"] is not None:
            dh = abs(r["old_height"] - r["new_height"])
            s["max_dh"] = max(s["max_dh"], dh)
            s["height_differs"] += dh > args.tolerance_m
    print(f"{'task':16s} {'label':8s} {'n':>3s} {'kind differs':>12s} {'height > tol':>12s} {'max dh mm':>9s} {'min IoU':>7s} {'unknown':>7s}")
    for (task, label), s in sorted(stats.items()):
        ious = [r["polygon_iou"] for r in rows if r.get("task") == task and r.get("label") == label and r.get("polygon_iou") is not None]
        iou = f"{min(ious):7.2f}" if ious else f"{'-':>7s}"
        print(f"{task:16s} {label:8s} {s['n']:3d} {s['kind_differs']:12d} {s['height_differs']:12d} {1000 * s['max_dh']:9.2f} {iou} {s['unknown']:7d}")
    g = [r for r in rows if "grounding_old" in r]
    print(f"grounding: {sum(r['grounding_old'] == r['grounding_new'] for r in g)}/{len(g)} trials grounded the same")
    if args.forecast:
        for task in args.tasks.split(","):
            t = [r for r in g if r["task"] == task]
            shifts = [r["forecast_shift_cm"] for r in t if "forecast_shift_cm" in r]
            line = f"forecast {task}: feasible old {sum(r['feasible_old'] for r in t)}/{len(t)}, new {sum(r['feasible_new'] for r in t)}/{len(t)}"
            if shifts:
                line += f"; selected placements apart by median {np.median(shifts):.2f} cm, max {max(shifts):.2f} cm; identical in {sum(x < 1e-6 for x in shifts)}"
            if any("what_if_success_old" in r for r in t):
                line += f"; what-if successes old {sum(r.get('what_if_success_old', False) for r in t)}, new {sum(r.get('what_if_success_new', False) for r in t)}"
            print(line)
    for r in rows:
        if "object" in r and ("none" if r["new"] == "unknown" else r["new"]) != r["old"]:
            print(f"  {r['task']} seed {r['seed']} {r['object']}: {r['old']} -> {r['new']} ({r['reason']})")
    if args.json:
        write_json(args.json, rows, indent=1, default=float)


if __name__ == "__main__":
    sys.exit(main())
