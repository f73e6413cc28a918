# The simulator as hard as a real cluttered table (docs/clutter.md): 6 to 14 objects per scene
# (the task's and seeded clutter: touching, stacked, inside containers, same-coloured pairs,
# printed and patterned surfaces, a thin marker, a clear bottle, a black bag), a finite wooden
# table with its edges in view above a tiled floor, furniture beside it, and per-trial cameras
# looking down 25-50 degrees with up to 10 degrees of roll, at a RealSense's 640x480 with its
# depth holes. Masks withheld, as env=sim_nomask: detector=geometric finds the objects and
# labeller=sim names them (clutter included). Ground truth in obs.metadata["pairs"].
defaults:
  - sim
  - override /labeller@_global_.labeller: sim
  - _self_
provide_masks: false
image_width: 640
image_height: 480
camera_fov_deg: 55.0
far_m: 8.0  # the room's far walls stay in the picture (depth beyond 3 m reads as missing)
reset_settle_s: 1.0
depth_noise_model:
  lateral_sigma_px: 0.6
  hole_rate: 3.0e-4
  hole_radius_px: [1, 5]
  pixel_dropout_prob: 0.004
  edge_dropout_prob: 0.7
clutter:
  enabled: true
