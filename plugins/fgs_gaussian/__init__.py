"""fgs_gaussian: a first-party forecast-gs plugin."""
