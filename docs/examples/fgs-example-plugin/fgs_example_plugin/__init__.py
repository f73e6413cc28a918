"""An example third-party forecast-gs plugin (see docs/plugins.md)."""
