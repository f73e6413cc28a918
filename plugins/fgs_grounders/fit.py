"""Can a reference take the moved object? The test that settles a tie by name.

When a phrase names several objects equally well ("the box" matches the box and a 5 cm
fragment the detector also called "box"), the placement relation says which one is meant:
"into the box" needs a container whose floor the moved object fits on. ``HoldTest`` answers
that from the representation's support surfaces and the moved object's footprint:

* ``inside``: a ``container`` support whose extents are at least ``inside_fraction`` (0.8)
  of the moved object's footprint extents, long side against long side;
* ``on``: any support whose extents are at least ``on_fraction`` (0.5) of the footprint's
  (an object may overhang a support, not rest on a crumb);
* ``within`` / ``default``: either, by the support's kind;
* any other relation (``left_of``, ``near``...): no test (every object can be a landmark).

Extents are metres along the principal axes of the x, y points (world frame): a cutter turned
45 degrees is still 12 x 3 cm. A reference without measured supports cannot be shown to hold
anything. The grounder uses the test only among candidates that all carry the asked name
(see ``fgs_grounders.matching``), never to guess what a vague word means.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from fgs_core.types import SceneObject, SupportSurface

__all__ = ["HoldTest", "PLACEMENT_RELATIONS", "footprint_extents"]

PLACEMENT_RELATIONS = frozenset({"inside", "on", "within", "default"})


def footprint_extents(xy: np.ndarray) -> tuple[float, float]:
    """(long, short) extents in metres of (N, 2) points along their principal axes."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        return 0.0, 0.0
    centred = xy - xy.mean(axis=0)
    _, vecs = np.linalg.eigh(centred.T @ centred)
    proj = centred @ vecs
    ext = np.sort(proj.max(axis=0) - proj.min(axis=0))[::-1]
    return float(ext[0]), float(ext[1])


@dataclass(frozen=True)
class HoldTest:
    """Whether a reference can take ``moved`` for ``relation`` (see the module doc)."""

    moved: SceneObject
    relation: str
    inside_fraction: float = 0.8
    on_fraction: float = 0.5

    @property
    def applies(self) -> bool:
        """True for the placement relations; other relations make no demand on a reference."""
        return self.relation in PLACEMENT_RELATIONS

    @cached_property
    def footprint(self) -> tuple[float, float]:
        """(long, short) extents of the moved object's footprint, computed once per test."""
        return footprint_extents(np.asarray(self.moved.points)[:, :2])

    def _fits(self, support: SupportSurface, need: tuple[float, float]) -> bool:
        if support.kind == "container":
            frac = self.on_fraction if self.relation == "on" else self.inside_fraction
        elif self.relation == "inside":
            return False  # "into" needs an interior
        else:
            frac = self.on_fraction
        have = footprint_extents(support.polygon)
        return have[0] >= frac * need[0] and have[1] >= frac * need[1]

    def __call__(self, ref: SceneObject) -> bool:
        """True when one of ``ref``'s support surfaces can take the moved object."""
        if not self.applies or ref.id == self.moved.id:
            return False
        need = self.footprint
        return any(self._fits(s, need) for s in ref.supports)

    def describe(self) -> str:
        long_, short = self.footprint
        return f"can take {self.moved.id} ({100 * long_:.0f} x {100 * short:.0f} cm) {self.relation!r} it"
