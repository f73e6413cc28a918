"""fgs_grounders: a first-party forecast-gs plugin."""
