"""fgs_sim: a first-party forecast-gs plugin."""
