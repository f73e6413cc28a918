"""The application layer: the episode runner (``fgs_core.app.pipeline.Episode``), the ``fgs``
command and its built-in commands, and the files an episode and a benchmark write. It imports
the contract (``fgs_core``'s own modules) and the geometry library (``fgs_core.geometry``);
neither imports it (docs/architecture.md)."""
