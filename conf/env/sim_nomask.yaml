# The simulator with the instance masks withheld, as a real camera delivers its frames: the
# system's own segmentation (detector=geometric) finds the objects, and labeller=sim, the
# stand-in for a vision-language model, names them from the simulator's truth with the confusion
# noise of env=sim's detector. Perception claims are measured here (docs/perception.md).
defaults:
  - sim
  - override /labeller@_global_.labeller: sim
  - _self_
provide_masks: false
