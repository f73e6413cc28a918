# The layout and numbers of the paper's Table I, which `fgs report` prints beside ours.
# tasks: the column groups in order (name: the task's name, title: as printed); rows: the metric
# rows (key: a summary.json field, "rate" for k/n, "rate_ci" for its 95 % Wilson interval;
# decimals: null for those two); columns: per
# task, per variant, the paper's figures (null: not reported). `fgs report --paper FILE` takes
# another file of this layout.
title: Table I of the paper, a real UR5 (human-assisted = `human`)
source: paper (real UR5)
trials: 25
tasks:
- name: cutter_to_box
  title: Cutter to Box
- name: apple_to_bowl
  title: Apple to Bowl
- name: sponge_to_tray
  title: Sponge to Tray
rows:
- title: Max Consecutive
  key: max_consecutive
  decimals: 0
- title: Mean Consecutive
  key: mean_consecutive
  decimals: 1
- title: Successful Place Rate
  key: rate
  decimals: null
- title: 95 % interval (Wilson)
  key: rate_ci
  decimals: null
- title: Mean Position Error (cm)
  key: position_error_cm_mean
  decimals: 2
- title: Std Position Error (cm)
  key: position_error_cm_std
  decimals: 2
columns:
  cutter_to_box:
    no_depth:
      successes: 0
      max_consecutive: 0
      mean_consecutive: 0.0
      position_error_cm_mean: null
      position_error_cm_std: null
    auto:
      successes: 21
      max_consecutive: 8
      mean_consecutive: 6.4
      position_error_cm_mean: 1.8
      position_error_cm_std: 0.7
    human:
      successes: 23
      max_consecutive: 11
      mean_consecutive: 9.6
      position_error_cm_mean: 1.5
      position_error_cm_std: 0.6
    rekep:
      successes: 15
      max_consecutive: 6
      mean_consecutive: 4.2
      position_error_cm_mean: null
      position_error_cm_std: null
  apple_to_bowl:
    no_depth:
      successes: 3
      max_consecutive: 2
      mean_consecutive: 0.5
      position_error_cm_mean: 6.1
      position_error_cm_std: 2.5
    auto:
      successes: 23
      max_consecutive: 11
      mean_consecutive: 9.3
      position_error_cm_mean: 5.6
      position_error_cm_std: 2.1
    human:
      successes: 24
      max_consecutive: 13
      mean_consecutive: 11.8
      position_error_cm_mean: 5.0
      position_error_cm_std: 1.8
    rekep:
      successes: 19
      max_consecutive: 7
      mean_consecutive: 6.5
      position_error_cm_mean: null
      position_error_cm_std: null
  sponge_to_tray:
    no_depth:
      successes: 0
      max_consecutive: 0
      mean_consecutive: 0.0
      position_error_cm_mean: null
      position_error_cm_std: null
    auto:
      successes: 16
      max_consecutive: 6
      mean_consecutive: 5.3
      position_error_cm_mean: 3.8
      position_error_cm_std: 1.3
    human:
      successes: 19
      max_consecutive: 7
      mean_consecutive: 7.6
      position_error_cm_mean: 3.3
      position_error_cm_std: 1.1
    rekep:
      successes: 10
      max_consecutive: 4
      mean_consecutive: 3.9
      position_error_cm_mean: null
      position_error_cm_std: null
