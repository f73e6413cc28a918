"""Class-agnostic instances scored against true masks (the simulator's own segmentation):
which object each instance is, for bench/bench_detector.py and the detector tests."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

__all__ = ["match_instances"]


def match_instances(instances: Sequence, truth_masks: Sequence[Mapping[str, tuple]]) -> list[tuple[str | None, float]]:
    """(object name or None, its share of the instance's mask pixels) per instance: the
    object that covers most of the instance's mask pixels over all views, when it covers at
    least half of them. ``truth_masks`` holds per frame ``{name: (label, bool mask)}`` (as
    ``SimEnv.true_instance_masks`` gives)."""
    out: list[tuple[str | None, float]] = []
    for inst in instances:
        counts: dict[str, int] = {}
        total = 0
        for fi, m in enumerate(inst.masks):
            if m is None:
                continue
            total += int(m.sum())
            for name, (_, tm) in truth_masks[fi].items():
                k = int(np.count_nonzero(m & tm))
                if k:
                    counts[name] = counts.get(name, 0) + k
        if not counts:
            out.append((None, 0.0))
            continue
        best = max(counts, key=counts.get)
        share = counts[best] / max(total, 1)
        out.append((best if share >= 0.5 else None, share))
    return out
