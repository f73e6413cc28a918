# @package _global_
# Forecast-GS with the paper's semantic Gaussian representation (depth-supervised), automatic selection.
defaults:
  - override /representation: gaussian
  - override /selector: auto
variant: gaussian
