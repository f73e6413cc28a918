"""The target region a sampler draws placements from.

The region comes from the primary relation's registered kind (``fgs_core.relations``): its
``region`` function, or the default for its kind (``fgs_core.geometry.placement.support_region`` for
a kind with a support, such as ``inside`` a container or ``on`` a surface: the reference's
support polygon shrunk by the object's radius times ``inset_inside``/``inset_on``;
``fgs_core.geometry.placement.band_region`` otherwise: a band about the reference from its gap
parameters, a sector about a directional kind's direction). With no reference at all it is
the table's measured outline (``fgs_core.geometry.table_extent``; the workspace's x,y rectangle
where it cannot be measured) shrunk by the object's radius.
``TargetRegion.map_unit`` sends (n,2) samples of the unit square onto the region's area
uniformly, so uniform, Sobol and grid samplers share it.
"""

from __future__ import annotations

from fgs_core.geometry.placement import ObjectGeometry, TargetRegion, inset_polygon, object_geometry
from fgs_core.geometry.table_extent import table_extent
from fgs_core.relations import RegionOptions, primary_relation, relation_direction, relation_kind, resolve_params
from fgs_core.types import Scene, TaskSpec

__all__ = ["TargetRegion", "target_region"]


def target_region(scene: Scene, task: TaskSpec, options: RegionOptions | None = None) -> tuple[TargetRegion, ObjectGeometry]:
    """The region of ``task`` in ``scene`` and the moved object's geometry.

    ``options``: the sampler's region options (``fgs_core.relations.RegionOptions``, which a
    region sampler's config extends; None: its defaults): ``inset_inside``/``inset_on``: a
    support polygon is shrunk by this fraction of the object's horizontal radius;
    ``clearance`` (m): the object is placed this far above its support so it is released just
    above it; ``band_width`` (m) a band's radial width when the relation has no ``max_gap``.
    """
    from fgs_core.geometry.placement import band_region, support_region

    options = RegionOptions() if options is None else options
    obj = object_geometry(scene.object(task.object_id), scene.table_height)
    rel = primary_relation(task)
    if rel is not None:
        spec = relation_kind(rel.kind)
        params = resolve_params(rel)
        if spec.region is not None:
            region = spec.region(scene, rel, obj, params, options)
        elif spec.support is not None:
            region = support_region(scene, rel, obj, params, options, spec.support)
        else:
            region = band_region(scene, rel, obj, params, options, relation_direction(rel, scene, options.base_yaw))
        if not isinstance(region, TargetRegion):
            raise TypeError(f"relation kind {rel.kind!r}: its region function returned {type(region).__name__}, not a TargetRegion")
        return region, obj
    rest = scene.table_height + obj.below + options.clearance
    table = table_extent(scene).polygon
    return TargetRegion("polygon", scene.table_height, rest, polygon=inset_polygon(table, obj.radius), relation=None), obj
