# @package _global_
# The ReKep-style baseline: keypoints on the object and the target, relations compiled into
# keypoint costs, one subgoal solved (global then local) and executed. No candidate set and no
# evaluation of a forecast final state. Same world, planner and execution as Forecast-GS.
defaults:
  - override /sampler: rekep
  - override /scorer: rekep_cost
  - override /selector: auto
num_candidates: 1
max_plan_attempts: 1
variant: rekep
