"""Class-agnostic instances scored against true masks (the simulator's own segmentation, or
a synthetic scene's label images): which object each instance is, for
bench/bench_detector.py and the detector tests."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

__all__ = ["match_instances", "match_shapes"]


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


def match_shapes(instances: Sequence, truth_labels: Sequence[np.ndarray], n_shapes: int) -> tuple[list[list[int]], list[int]]:
    """(per shape, the indices of the instances it is the match of; the indices of the
    instances that match none) against per-frame label images (``truth_labels``: the shape's
    index per pixel, -1 the table, -2 nothing; as ``fgs_core.testing.frames.make_observation``
    gives). An instance matches the shape that covers most of its mask pixels over all views,
    when it covers at least half of them."""
    found: list[list[int]] = [[] for _ in range(n_shapes)]
    extras: list[int] = []
    for k, inst in enumerate(instances):
        counts = np.zeros(n_shapes + 2)
        for m, t in zip(inst.masks, truth_labels):
            if m is not None:
                counts += np.bincount(t[m] + 2, minlength=n_shapes + 2)
        best = int(counts.argmax()) - 2
        if best >= 0 and counts[best + 2] >= 0.5 * counts.sum():
            found[best].append(k)
        else:
            extras.append(k)
    return found, extras
