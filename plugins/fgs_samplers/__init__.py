"""fgs_samplers: a first-party forecast-gs plugin."""
