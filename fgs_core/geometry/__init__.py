"""The geometry library: points, polygons, meshes, placement, support surfaces, free room and
camera alignment, numpy and scipy only. It imports nothing of the core but the contract
(``fgs_core.types``, ``fgs_core.errors``), and never looks a relation up: a relation's
direction or support is passed in (docs/architecture.md)."""
