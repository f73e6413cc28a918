"""fgs_planners: a first-party forecast-gs plugin."""
