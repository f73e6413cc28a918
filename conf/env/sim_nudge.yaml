# The simulator with a perturbation for multi-goal tasks (docs/sequences.md): after each step's
# release, in 30 % of steps (seeded) the object just released is nudged 4 cm sideways, as an apple
# that rolls, so the sequence must notice it on re-observation and replan.
defaults:
  - sim
  - _self_
step_nudge_probability: 0.3
