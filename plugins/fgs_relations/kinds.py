"""The first-party relation kinds: ``inside``, ``on``, ``near``, ``next_to``, ``away_from``,
``aligned_with``, ``upright`` and the directional ``left_of``, ``right_of``, ``in_front_of``,
``behind``. Their meaning in words and numbers is ``docs/relations.md``; the energies are
``fgs_relations.energies``, the success tests ``fgs_relations.success``."""

from __future__ import annotations

from fgs_core.geometry.placement import band_region
from fgs_core.relations import Param, RelationKind, relation_direction
from fgs_relations import energies as E
from fgs_relations.success import holds_away, holds_band, holds_direction, holds_inside, holds_on, holds_upright

__all__ = ["first_party_kinds", "DIRECTIONAL"]

DIRECTIONAL = {"left_of": "left", "right_of": "right", "in_front_of": "front", "behind": "back"}

_FRAME = Param("robot", "-", "direction frame: 'robot' (x forward, y left) or 'camera:NAME'")


def _away_region(scene, relation, obj, params, options):
    """A band from ``min_gap`` out to ``min_gap`` + the samplers' ``band_width``: keep-out has no upper bound."""
    return band_region(scene, relation, obj, params, options, relation_direction(relation, scene, options.base_yaw),
                       max_gap=float(params["min_gap"]) + options.band_width)


def _aligned_region(scene, relation, obj, params, options):
    """Alignment says nothing about distance: a band up to 8 cm from the reference."""
    return band_region(scene, relation, obj, params, options, relation_direction(relation, scene, options.base_yaw), min_gap=0.0, max_gap=0.08)


_PREFER_WEIGHT = Param(0.5, "-", "weight of the preference for the preferred gap (ranks accepted placements only; 0: none)")


def _band_params(max_gap: float, prefer_gap: float) -> dict[str, Param]:
    return {
        "min_gap": Param(0.0, "m", "smallest clearance to the reference (or distance to the side anchor)"),
        "max_gap": Param(max_gap, "m", "largest clearance to the reference (or distance to the side anchor)"),
        "side": Param(None, "-", "optional anchor on the reference: left, right, front, back or center"),
        "side_fraction": Param(0.8, "fraction", "how far from the reference's centre towards its edge the anchor lies"),
        "frame": _FRAME,
        "prefer_gap": Param(prefer_gap, "m", "the clearance a person means: close to the reference, clear of it"),
        "prefer_weight": _PREFER_WEIGHT,
    }


def first_party_kinds() -> list[RelationKind]:
    kinds = [
        RelationKind(
            "inside", "containment in a container's interior, a margin from the walls, below the rim", E.energy_inside,
            params={
                "margin": Param(0.01, "m", "the centroid must be at least this far inside the container's interior polygon"),
                "footprint_weight": Param(1.0, "-", "weight of the mean overhang of the footprint beyond the interior polygon"),
                "height_tol": Param(0.01, "m", "how far the bottom may sink below the floor"),
            },
            support="inside", holds=holds_inside,
        ),
        RelationKind(
            "on", "resting on a support surface with enough footprint overlap", E.energy_on,
            params={
                "margin": Param(0.0, "m", "the centroid must be at least this far inside the surface polygon"),
                "overlap": Param(0.6, "fraction", "the fraction of the footprint that must lie over the surface"),
                "height_tol": Param(0.01, "m", "allowed gap between the object's bottom and the surface"),
            },
            support="on", holds=holds_on,
        ),
        RelationKind("near", "a clearance band to the reference, or closeness to a side of it", E.energy_near,
                     params=_band_params(0.08, 0.02), holds=holds_band, preference=E.preference_band),
        RelationKind("next_to", "a tight clearance band to the reference", E.energy_next_to, params=_band_params(0.04, 0.015),
                     holds=holds_band, preference=E.preference_band),
        RelationKind(
            "away_from", "keep-out: at least min_gap of clearance from the reference", E.energy_away_from,
            params={"min_gap": Param(0.10, "m", "smallest clearance to the reference")}, region=_away_region,
            holds=holds_away,
        ),
        RelationKind(
            "aligned_with", "yaw alignment of the object's principal axis with the reference's", E.energy_aligned_with,
            params={
                "offset_deg": Param(0.0, "deg", "wanted angle between the two principal axes (90: perpendicular)"),
                "tolerance_deg": Param(10.0, "deg", "allowed deviation before the energy grows"),
                "symmetric": Param(True, "bool", "axes are undirected (180 deg periodic)"),
            },
            region=_aligned_region,
        ),
        RelationKind(
            "upright", "the object keeps its current vertical", E.energy_upright, needs_reference=False,
            params={"max_tilt_deg": Param(10.0, "deg", "allowed tilt of the object's current vertical")},
            holds=holds_upright,
        ),
    ]
    for kind, side in DIRECTIONAL.items():
        kinds.append(
            RelationKind(
                kind, f"{kind.replace('_', ' ')} the reference, seen from the frame's viewer", E.energy_direction(kind),
                params={
                    "min_gap": Param(0.01, "m", "smallest clearance along the direction"),
                    "max_gap": Param(0.20, "m", "largest clearance along the direction"),
                    "lateral_slack": Param(0.03, "m", "allowed sideways offset beyond the reference's half width"),
                    "frame": _FRAME,
                    "prefer_gap": Param(0.02, "m", "the clearance along the direction a person means: close, clear of the reference"),
                    "prefer_lateral": Param(0.5, "-", "weight of the sideways offset in the preference (straight along the direction)"),
                    "prefer_weight": _PREFER_WEIGHT,
                },
                direction=side,
                holds=holds_direction(side),
                preference=E.preference_direction(kind),
            )
        )
    order = ["inside", "on", "near", "next_to", *DIRECTIONAL, "aligned_with", "upright", "away_from"]
    return sorted(kinds, key=lambda k: order.index(k.kind))  # the order the LLM grounder's prompt lists them in
