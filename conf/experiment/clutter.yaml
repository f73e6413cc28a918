# @package _global_
# Planning in clutter (docs/forecasting.md, "Free room in clutter"): the candidates go to the
# free cells of an occupancy map of the table inside the target region (sampler=free_space),
# and while none of them is feasible more are drawn, doubling, up to max_candidates.
defaults:
  - override /sampler: free_space
max_candidates: 256
variant: clutter
