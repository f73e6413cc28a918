# @package _global_
# Planning in clutter (docs/forecasting.md, "Free room in clutter"; docs/planning.md, "Grasps in
# clutter"): the candidates go to the free cells of an occupancy map of the table inside the
# target region (sampler=free_space), and while none of them is feasible more are drawn,
# doubling, up to max_candidates. The pick: suction contacts spread over the object's top and
# ranked by the room around the tool and wrist, and the carried hull without the points under
# a touching neighbour, and contact with the neighbours in the last 4 cm of the lift and the descent.
defaults:
  - override /sampler: free_space
max_candidates: 256
variant: clutter
planner:
  grasp_spread: true
  # contacts at 85 % of a long object's half-length too: a thin cutter against a jar's round
  # side clears the 2 cm tool only towards its ends
  grasp_along: [0.0, -0.5, 0.5, -0.85, 0.85]
  max_grasps: 24
  carried_trim_m: 0.015
  max_planning_time_s: 20.0  # for one candidate, all its grasps (24 here, against 9)
  # the carried object may brush what stands around its place (or its grasp) in the last 4 cm
  # (2 cm by default): in a crowded bowl or bin the forecast rests it against a neighbour, and
  # a straight descent meets the neighbour's padded boxes before the last 2 cm
  contact_tolerance: 0.04
# a directional placement ("in front of the box") accepted only 2.5 cm clear of its reference,
# where the relation asks 1 cm: a reconstructed footprint can be short of the object (a
# cutter's 3 mm blade leaves no points), and a forecast 1 cm in front of the box ended 4 mm
# inside its span
scorer:
  options:
    constraints:
      params:
        in_front_of: {min_gap: 0.025}
        behind: {min_gap: 0.025}
        left_of: {min_gap: 0.025}
        right_of: {min_gap: 0.025}
