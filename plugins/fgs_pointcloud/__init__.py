"""fgs_pointcloud: a first-party forecast-gs plugin."""
