"""fgs_scorers: a first-party forecast-gs plugin."""
