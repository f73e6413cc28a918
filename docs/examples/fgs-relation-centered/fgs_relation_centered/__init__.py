"""An example relation package for forecast-gs: ``centered_on`` (see README.md)."""
