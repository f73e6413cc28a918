"""Diagnostic: how well does the scorer rank the candidates, judged by the simulator?

For each seed of a task, runs the pipeline up to scoring (observe, reconstruct, ground,
sample, score), then asks the simulator's ground-truth what-if (``env.check_candidate``)
about *every* candidate, and prints per seed: how many candidates succeed by ground truth,
how many the scorer keeps (feasible), the confusion between the two, whether the automatic
pick (the best feasible) succeeds and whether any candidate does (what an oracle could
reach). Mis-ranked cases list the terms of the automatic pick. ``--compare`` scores the same
candidates with other composites and counts how often their automatic pick succeeds, to see
which terms pay for themselves.

    python bench/diagnose_ranking.py task=apple_to_bowl --seeds 0-4 [scorer=... sampler=...]

This places objects by ground truth, so it measures only the forecast and its ranking (not
grasping or motion): a diagnostic, never a result.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from fgs_core.app.atomic import write_json


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-4")
    ap.add_argument("--json", default=None, help="write the per-seed records here")
    ap.add_argument(
        "--compare", nargs="*", default=[],
        help="composite variants to compare on the same candidates, each a comma-separated list of sub-scorers "
        "(e.g. constraints,workspace constraints,workspace,fcl)",
    )
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. task=cutter_to_box scorer.lam=2")
    args = ap.parse_args()

    from hydra import compose, initialize_config_module

    from fgs_core.app.pipeline import Episode, build_components
    from fgs_core.registry import get_plugin_system, register_configs
    from fgs_core.types import Forecast

    register_configs(get_plugin_system())
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(args.overrides))
    c = build_components(cfg)
    from fgs_scorers.composite import CompositeScorer

    variants = {spec: CompositeScorer(scorers=spec.split(",")) for spec in args.compare}
    records = []
    try:
        for seed in _seeds(args.seeds):
            episode = Episode(cfg, c, seed=seed)  # the episode's stages up to the ranking
            result = episode.run(until="scoring")
            if result.failure_reason is not None:
                raise SystemExit(f"seed {seed}: {result.failure_reason}: {result.error}")
            scene, task, cands, scores, fc = episode.scene, episode.task, episode.candidates, episode.scores, episode.forecast
            gt = [c.env.check_candidate(x) for x in cands]
            ok = np.array([bool(g["success"]) for g in gt])
            feas = np.array([s.feasible for s in scores])
            auto = fc.feasible_ranking[0] if fc.feasible_ranking else None
            rank_of_first_ok = next((r for r, i in enumerate(fc.feasible_ranking) if ok[i]), None)
            rec = {
                "seed": seed,
                "n": len(cands),
                "gt_success": int(ok.sum()),
                "feasible": int(feas.sum()),
                "feasible_and_ok": int((feas & ok).sum()),
                "rejected_but_ok": int((~feas & ok).sum()),
                "kept_but_fail": int((feas & ~ok).sum()),
                "auto": auto,
                "auto_ok": bool(ok[auto]) if auto is not None else False,
                "rank_of_first_ok": rank_of_first_ok,
                "auto_terms": dict(scores[auto].terms) if auto is not None else None,
                "auto_gt": {k: v for k, v in gt[auto].items() if k != "final_position"} if auto is not None else None,
                "rejected_ok_reasons": sorted({scores[i].reason.split(" (")[0] for i in np.flatnonzero(~feas & ok)}),
                "kept_fail_reasons": sorted({str(gt[i]["failure_reason"]) for i in np.flatnonzero(feas & ~ok)}),
            }
            rec["variants"] = {}
            for spec in args.compare:
                sub = variants[spec].score(scene, task, cands)
                vf = Forecast.rank(cands, sub)
                pick = vf.feasible_ranking[0] if vf.feasible_ranking else None
                rec["variants"][spec] = bool(ok[pick]) if pick is not None else False
            records.append(rec)
            print(
                f"seed {seed}: gt ok {rec['gt_success']}/{rec['n']}, kept {rec['feasible']}, kept&ok {rec['feasible_and_ok']}, "
                f"rejected-but-ok {rec['rejected_but_ok']} {rec['rejected_ok_reasons']}, kept-but-fail {rec['kept_but_fail']} "
                f"{rec['kept_fail_reasons']}; auto {'OK' if rec['auto_ok'] else 'FAIL'} (first ok at rank {rank_of_first_ok})",
                flush=True,
            )
            if not rec["auto_ok"] and auto is not None:
                print(f"   auto pick terms: { {k: round(v, 4) for k, v in rec['auto_terms'].items() if v} } gt: {rec['auto_gt']}")
    finally:
        c.close()
    n = len(records)
    print(f"\nauto picks that succeed: {sum(r['auto_ok'] for r in records)}/{n}; "
          f"seeds with any successful candidate: {sum(r['gt_success'] > 0 for r in records)}/{n}")
    for spec in args.compare:
        print(f"  variant {spec}: auto picks that succeed {sum(r['variants'][spec] for r in records)}/{n}")
    if args.json:
        write_json(args.json, records, indent=1, default=str)


if __name__ == "__main__":
    sys.exit(main())
