# @package _global_
# The paper's "w/o Depth" column: Gaussians fitted without depth supervision (no depth in the
# initialisation, no depth loss), automatic selection.
defaults:
  - override /representation: gaussian
  - override /selector: auto
representation:
  depth_supervision: false
variant: no_depth
