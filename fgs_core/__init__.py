"""forecast-gs core, in three layers (docs/architecture.md): the contract (the modules at this
level: types, errors, component protocols, hook specifications, the registry, the config
schema, the relation registry), the geometry library (``fgs_core.geometry``) and the
application (``fgs_core.app``: the episode runner, the ``fgs`` command).

Importing this package imports no heavy library (torch, open3d, pybullet, pinocchio, placo,
ompl); plugins import them when a component is instantiated.
"""

from fgs_core.errors import ConfigError, FgsError, GroundingError, NotBuiltError, ObservationError
from fgs_core.hookspecs import hookimpl
from fgs_core.interfaces import KINDS

__version__ = "0.1.0"

__all__ = ["hookimpl", "KINDS", "FgsError", "ConfigError", "GroundingError", "ObservationError", "NotBuiltError", "__version__"]
