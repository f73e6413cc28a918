# @package _global_
# Ours beyond the paper: the composite score plus a physics settle check of each candidate in a
# copy of the reconstructed scene (never the simulator's ground truth).
defaults:
  - override /selector: auto
scorer:
  scorers: [constraints, workspace, fcl, support, pybullet]
variant: pybullet_scorer
