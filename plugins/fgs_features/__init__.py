"""fgs_features: a first-party forecast-gs plugin."""
