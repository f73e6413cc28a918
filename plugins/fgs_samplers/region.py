"""The target region a sampler draws placements from.

The region comes from the primary relation's registered kind (``fgs_core.relations``): its
``region`` function, or the default for its kind (``fgs_core.geometry.placement.support_region`` for
a kind with a support, such as ``inside`` a container or ``on`` a surface: the reference's
support polygon shrunk by the object's radius times ``inset_inside``/``inset_on``;
``fgs_core.geometry.placement.band_region`` otherwise: a band about the reference from its gap
parameters, a sector about a directional kind's direction). With no reference at all it is
the workspace's x,y rectangle shrunk by the object's radius, on the table.
``TargetRegion.map_unit`` sends (n,2) samples of the unit square onto the region's area
uniformly, so uniform, Sobol and grid samplers share it.
"""

from __future__ import annotations

import numpy as np

from fgs_core.geometry.placement import ObjectGeometry, TargetRegion, inset_polygon, object_geometry
from fgs_core.relations import RegionOptions, primary_relation, relation_kind, resolve_params
from fgs_core.types import Scene, TaskSpec

__all__ = ["TargetRegion", "target_region"]


def target_region(
    scene: Scene,
    task: TaskSpec,
    inset_inside: float = 1.0,
    inset_on: float = 0.5,
    clearance: float = 0.005,
    sector_half_angle_deg: float = 35.0,
    band_width: float = 0.15,
    base_yaw: float = 0.0,
) -> tuple[TargetRegion, ObjectGeometry]:
    """The region of ``task`` in ``scene`` and the moved object's geometry.

    The keyword options are ``fgs_core.relations.RegionOptions``'s: ``inset_inside``/
    ``inset_on``: a support polygon is shrunk by this fraction of the object's horizontal
    radius; ``clearance`` (m): the object is placed this far above its support so it is
    released just above it; ``band_width`` (m) a band's radial width when the relation has no
    ``max_gap``.
    """
    from fgs_core.geometry.placement import band_region, support_region

    options = RegionOptions(inset_inside, inset_on, clearance, sector_half_angle_deg, band_width, base_yaw)
    obj = object_geometry(scene.object(task.object_id), scene.table_height)
    rel = primary_relation(task)
    if rel is not None:
        spec = relation_kind(rel.kind)
        params = resolve_params(rel)
        if spec.region is not None:
            region = spec.region(scene, rel, obj, params, options)
        elif spec.support is not None:
            region = support_region(scene, rel, obj, params, options)
        else:
            region = band_region(scene, rel, obj, params, options)
        if not isinstance(region, TargetRegion):
            raise TypeError(f"relation kind {rel.kind!r}: its region function returned {type(region).__name__}, not a TargetRegion")
        return region, obj
    rest = scene.table_height + obj.below + clearance
    lo, hi = np.asarray(scene.workspace.lower, dtype=float), np.asarray(scene.workspace.upper, dtype=float)
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    return TargetRegion("polygon", scene.table_height, rest, polygon=inset_polygon(box, obj.radius), relation=None), obj
