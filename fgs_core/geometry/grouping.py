"""Joining items pairwise until no pair joins: the loop behind merging coplanar plane pieces and
same-named instance fragments."""

from __future__ import annotations

from typing import Callable, Optional, Sequence, TypeVar

T = TypeVar("T")


def merge_pairs(items: Sequence[T], join: Callable[[T, T], Optional[T]]) -> list[T]:
    """Join items two at a time until no pair joins.

    ``join(a, b)`` returns the joined item, or ``None`` when ``a`` and ``b`` stay apart. Pairs
    are tried in order (``i < j``, the first ``i`` first); a joined pair takes ``i``'s place,
    ``j`` is removed, and the scan starts again from the first pair. The order of the items that
    were not joined is kept."""
    out = list(items)
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                joined = join(out[i], out[j])
                if joined is None:
                    continue
                out[i] = joined
                del out[j]
                merged = True
                break
            if merged:
                break
    return out
