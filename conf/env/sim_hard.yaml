# The simulator as a less controlled rig than `env=sim`: the calibration error of a quick
# hand-eye calibration (per trial and camera, 5 mm and 0.5 degrees standard deviation, each axis)
# and the detection errors of an open-vocabulary detector with promptable masks on a cluttered
# table (a visible object missed in 10 % of views, a wrong label in 5 %, mask boundaries off by
# up to 3 pixels). Depth noise as in `env=sim`. Chosen from those sources, not tuned to any
# result: see docs/results.md.
defaults:
  - sim
  - _self_
calibration_noise_m: 0.005
calibration_noise_deg: 0.5
detection_noise_model:
  miss_prob: 0.10
  wrong_label_prob: 0.05
  max_mask_morph_px: 3
