"""Candidates placed by hand for scorer tests."""

import numpy as np

from fgs_core.geometry.placement import object_geometry, yaw_transforms
from fgs_core.types import Candidate


def place(scene, obj_id, xy, z_bottom=None, yaw=0.0):
    """A candidate putting ``obj_id``'s centroid at ``xy`` with its bottom at ``z_bottom``
    (default: where it is now), turned by ``yaw``."""
    g = object_geometry(scene.object(obj_id), scene.table_height)
    z = g.centroid[2] if z_bottom is None else z_bottom + g.below
    T = yaw_transforms(g.centroid, np.array([[xy[0], xy[1], z]]), np.array([yaw]))[0]
    return Candidate(object_id=obj_id, T=T, provenance={"xy": list(xy)})
