"""fgs_lerobot: ``fgs export lerobot``, the executed trials of benchmark runs as a LeRobot dataset."""
