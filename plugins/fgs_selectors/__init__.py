"""fgs_selectors: a first-party forecast-gs plugin."""
