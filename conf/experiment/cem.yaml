# @package _global_
# Ours beyond the paper: cross-entropy refinement of the candidates, automatic selection.
defaults:
  - override /sampler: cem
  - override /selector: auto
variant: cem
