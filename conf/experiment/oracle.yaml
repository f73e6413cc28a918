# @package _global_
# Diagnostic upper bound of the candidate set (stands for the paper's "Human-assisted" column):
# the simulator checks candidates against ground truth. Simulation only; never the method.
defaults:
  - override /selector: oracle
variant: oracle
