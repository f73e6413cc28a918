"""forecast-gs core: types, component contracts, plugin system and the pipeline.

Importing this package imports no heavy library (torch, open3d, pybullet, pinocchio, placo,
ompl); plugins import them when a component is instantiated.
"""

from fgs_core.hookspecs import hookimpl
from fgs_core.errors import ConfigError, FgsError, GroundingError, NotBuiltError, ObservationError
from fgs_core.interfaces import KINDS

__version__ = "0.1.0"

__all__ = ["hookimpl", "KINDS", "FgsError", "ConfigError", "GroundingError", "ObservationError", "NotBuiltError", "__version__"]
