"""``centered_on``: the moved object comes to rest on the reference's support surface (a
container's floor, a tray's top) with its centre within ``radius`` of that surface's middle.

One definition gives everything the pipeline needs:

* ``energy``: the candidates' horizontal distance beyond ``radius`` from the middle of the
  support polygon, plus how far their bottom lies below the support or above its rim (m);
* ``region``: the disc of ``radius`` about that middle, at the support's height, for the
  samplers;
* ``holds``: the success test a simulator applies to the true final state: the object's
  centre within ``radius`` + ``tolerance`` of the middle of the task's target region, between
  its floor and its rim;
* ``phrases``: what the rule-based grounder reads as this relation.

numpy and forecast-gs's core only.
"""

from __future__ import annotations

import numpy as np

from fgs_core.geometry.placement import TargetRegion, polygon_centroid, reference_surface
from fgs_core.relations import FinalState, Param, RelationKind

PARAMS = {
    "radius": Param(0.015, "m", "largest horizontal distance of the object's centre from the middle of the support"),
    "tolerance": Param(0.005, "m", "slack the success test allows beyond radius"),
}


def _middle(ref):
    surf = reference_surface(ref, "inside")  # the container's floor, else the reference's first support
    return surf, polygon_centroid(np.asarray(surf.polygon, dtype=float))


def energy(cand, ref, params, ctx):
    surf, middle = _middle(ref)
    off = np.linalg.norm(cand.centroid[:, :2] - middle, axis=1)
    rim = surf.height + max(surf.wall_height, 0.01)
    return (np.maximum(off - params["radius"], 0.0)
            + np.maximum(surf.height - 0.01 - cand.bottom, 0.0)
            + np.maximum(cand.bottom - rim, 0.0))


def region(scene, relation, obj, params, options):
    surf, middle = _middle(scene.object(relation.reference))
    return TargetRegion("band", surf.height, surf.height + obj.below + options.clearance, center=middle,
                        r_min=0.0, r_max=float(params["radius"]), reference_id=relation.reference, relation=relation.kind)


def holds(state: FinalState, params) -> bool:
    if state.region is None:
        raise ValueError("centered_on is judged against the task's target region (a container's interior or target.region)")
    centre, _ = state.in_reference_frame()
    reg = state.region
    off = float(np.hypot(*(centre[:2] - np.asarray(reg["center"], dtype=float))))
    return bool(off <= params["radius"] + params["tolerance"] and reg["z_floor"] - 0.005 <= centre[2] <= reg["z_rim"])


CENTERED_ON = RelationKind(
    "centered_on",
    "resting on the reference's support with the object's centre within radius of its middle",
    energy,
    params=PARAMS,
    support="inside",
    region=region,
    holds=holds,
    phrases=("centred in", "centered in", "centred on", "centered on", "dead centre of", "dead center of"),
)
