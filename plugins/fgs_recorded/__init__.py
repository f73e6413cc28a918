"""fgs_recorded: recorded RGB-D observations (capture folders, nerfstudio transforms.json) and an env that plans on them."""
