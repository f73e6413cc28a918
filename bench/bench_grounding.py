"""Accuracy and speed of a grounder on the instruction set.

    python bench/bench_grounding.py                       # grounder=rule on the shipped set
    python bench/bench_grounding.py --failures            # also list what it got wrong
    python bench/bench_grounding.py --set my_set.yaml --pick-best

Prints the accuracy (moved object, first reference and first relation kind all right, or a
GroundingError on a negative case), the accuracy per tag and the median grounding time (the
text model is loaded before timing starts). ``--json`` writes the summary to a file.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SET = ROOT / "tests" / "plugins" / "fgs_grounders" / "instructions.yaml"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", default=str(DEFAULT_SET), help="instruction set YAML (default: the shipped one)")
    ap.add_argument("--encoder", default="minilm", choices=["minilm", "hash"], help="text encoder of the rule grounder")
    ap.add_argument("--pick-best", action="store_true", help="resolve ambiguous references to the best match")
    ap.add_argument("--failures", action="store_true", help="list the cases it got wrong")
    ap.add_argument("--json", default=None, help="write the summary here")
    args = ap.parse_args(argv)
    os.environ.setdefault("HF_HUB_OFFLINE", "1")

    from fgs_grounders.instruction_set import evaluate, load_instruction_set, summarize
    from fgs_grounders.rule import RuleGrounder

    scenes, cases = load_instruction_set(args.set)
    grounder = RuleGrounder(text_encoder=args.encoder, pick_best=args.pick_best)  # loads the model
    evaluate(grounder, scenes, cases[:3])  # warm the caches of the first phrases and torch
    results = evaluate(grounder, scenes, cases)
    summary = summarize(results)
    by_tag: dict[str, list[bool]] = defaultdict(list)
    for r in results:
        for t in r.case.tags or ("untagged",):
            by_tag[t].append(r.ok)
    summary["by_tag"] = {t: {"n": len(v), "accuracy": sum(v) / len(v)} for t, v in sorted(by_tag.items())}
    print(f"instruction set: {args.set}")
    print(f"cases: {summary['cases']} ({summary['positive_cases']} positive, {summary['negative_cases']} negative)")
    print(f"accuracy: {summary['accuracy']:.1%}  (positive {summary['positive_accuracy']:.1%}, negatives rejected {summary['negatives_rejected']:.1%})")
    print(f"grounding time: median {summary['median_ms']:.2f} ms, p90 {summary['p90_ms']:.2f} ms, max {summary['max_ms']:.2f} ms"
          " (first pass: phrases not seen before are embedded on the spot)")
    warm = summarize(evaluate(grounder, scenes, cases))
    print(f"second pass (embeddings cached): median {warm['median_ms']:.2f} ms, max {warm['max_ms']:.2f} ms")
    summary["second_pass_median_ms"] = warm["median_ms"]
    for t, v in summary["by_tag"].items():
        print(f"  {t:14s} {v['accuracy']:6.1%}  (n={v['n']})")
    if args.failures:
        for r in results:
            if not r.ok:
                exp = "error" if r.case.error else f"{r.case.object} {r.case.relation} {r.case.reference}"
                print(f"FAIL [{r.case.scene}] {r.case.text!r}: expected {exp}; got {r.got}")
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
