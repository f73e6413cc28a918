"""Why an episode found no feasible candidate: the candidates' infeasibility reasons counted
(``reason_counts``) and one line that says what to try (``describe_failure``), with the room a
sampler measured in the target region (``fgs_core.geometry.occupancy.room_report``)."""

from __future__ import annotations

import re
from typing import Sequence

__all__ = ["reason_counts", "describe_failure"]

_COLLISION = re.compile(r"collision with (.+?) \(")
_RELATION = re.compile(r"relation violated: (E_[a-z0-9_]+)=")


def reason_counts(scores: Sequence) -> dict:
    """How many infeasible ``Score``s gave each kind of reason: ``outside_workspace``,
    ``relation`` (the relation's band/region: term -> count), ``collision`` (neighbour id ->
    count), ``support``, ``other`` (reason text -> count). A candidate with several reasons
    counts under each; ``infeasible`` is the number of infeasible candidates."""
    out: dict = {"candidates": len(scores), "infeasible": 0, "outside_workspace": 0, "relation": {}, "collision": {}, "support": 0, "other": {}}
    for s in scores:
        if s.feasible:
            continue
        out["infeasible"] += 1
        for part in [p.strip() for p in str(s.reason or "").split(";") if p.strip()] or ["(no reason given)"]:
            m_col, m_rel = _COLLISION.search(part), _RELATION.search(part)
            if part.startswith("outside the workspace"):
                out["outside_workspace"] += 1
            elif m_col:
                out["collision"][m_col.group(1)] = out["collision"].get(m_col.group(1), 0) + 1
            elif m_rel:
                out["relation"][m_rel.group(1)] = out["relation"].get(m_rel.group(1), 0) + 1
            elif part.startswith("unstable support"):
                out["support"] += 1
            else:
                key = part.split(":")[0][:60]
                out["other"][key] = out["other"].get(key, 0) + 1
    return out


def describe_failure(counts: dict, room: dict | None = None, relation: str | None = None, sampler: str | None = None,
                     max_candidates: int | None = None, footprints: dict | None = None) -> str:
    """One line for a ``no_feasible_candidate`` episode: why the candidates failed
    (``reason_counts``) and, when the sampler measured it, the room (``room_report``), with
    what to try that this run did not use (``sampler``: its name; ``max_candidates``: its cap).
    ``footprints``: {what: (id, x extent, y extent in cm)} of the moved object (``"object"``)
    and the surface it was to rest on (``"support"``), said when room exists and every
    candidate still failed: a footprint wider than its object is a neighbour's points in it."""
    parts = []
    if counts["outside_workspace"]:
        parts.append(f"{counts['outside_workspace']} outside the workspace")
    for term, n in sorted(counts["relation"].items(), key=lambda kv: -kv[1]):
        parts.append(f"{n} outside the relation's band ({term} too high)")
    for who, n in sorted(counts["collision"].items(), key=lambda kv: -kv[1]):
        parts.append(f"{n} into {who}")
    if counts["support"]:
        parts.append(f"{counts['support']} unstable on their support")
    for what, n in sorted(counts["other"].items(), key=lambda kv: -kv[1]):
        parts.append(f"{n} {what}")
    msg = f"no feasible candidate among {counts['candidates']}"
    if parts:
        msg += ": " + ", ".join(parts)
    if room is not None:
        where = f"the region of {relation!r}" if relation else "the target region"
        cm2 = lambda m2: f"{m2 * 1e4:.0f} cm2"  # noqa: E731
        msg += (f"; {where} covers {cm2(room['region_m2'])} of the table (cells of {room['cell_m'] * 100:g} cm, "
                f"{room['yaws']} yaws, {room['clearance_m'] * 100:g} cm clearance): {cm2(room['free_m2'])} free, "
                f"{cm2(room['outside_workspace_m2'])} outside the workspace or off the table, {cm2(room['occupied_m2'])} taken")
        if room["occupied_by"]:
            msg += " by " + ", ".join(f"{k} ({cm2(v)})" for k, v in room["occupied_by"].items())
        if room["free_m2"] <= 0:
            msg += "; no room: move or remove a neighbour, or loosen the relation's gaps (relations.<kind>.max_gap)"
        else:
            tries = [t for t, used in (("sampler=free_space", sampler == "free_space"), ("max_candidates=<more>", max_candidates is not None)) if not used]
            if tries:
                msg += "; room exists: try " + " or ".join(tries)
            else:
                fp = footprints or {}
                sizes = "".join(f"{fp[k][0]}'s {word} {fp[k][1]:.1f} x {fp[k][2]:.1f} cm, "
                                for k, word in (("object", "footprint"), ("support", "support")) if k in fp)
                msg += (f"; room exists, but the candidates drawn there all failed as counted above ({sizes}a footprint wider than "
                        "its object, or a reference whose reconstruction fills its own inside, shows in detections.png and scene.ply)")
    return msg
