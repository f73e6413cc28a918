# The simulator with the cameras' reported extrinsics off by a realistic calibration error:
# per trial and camera, a seeded offset of 2 mm and 0.2 degrees (standard deviation, each axis,
# applied in the camera frame), the order of a careful checkerboard calibration of a tabletop
# rig. The images are rendered from the true poses; only what the pipeline is told is wrong.
# A harder setting than the default `env=sim` (exact extrinsics): see docs/results.md.
defaults:
  - sim
  - _self_
calibration_noise_m: 0.002
calibration_noise_deg: 0.2
