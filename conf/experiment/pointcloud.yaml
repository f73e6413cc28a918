# @package _global_
# Ours beyond the paper: the fused point cloud instead of Gaussians, automatic selection.
defaults:
  - override /representation: pointcloud
  - override /selector: auto
variant: pointcloud
