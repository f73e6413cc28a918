# @package _global_
# Forecast-GS with automatic selection: argmin of E + lambda * Phi (the paper's "Auto Selection").
defaults:
  - override /selector: auto
variant: auto
