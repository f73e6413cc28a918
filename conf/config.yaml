# forecast-gs root config. Every component kind is a config group; pick one with
# `fgs run planner=placo`, set its fields with `planner.restarts=8`.
defaults:
  - fgs_schema           # the schema (fgs_core.config.RootConfig): the values below are typed
  - _self_               # then: the groups and the experiment below override these values
  - labeller: null       # names the detector's instances; null: they stay object_0, object_1, ...
  - env: sim             # (after labeller: env=sim_nomask sets labeller=sim)
  - detector: geometric  # runs only on frames that came without instance masks (a real camera's)
  - features: sim_detector
  - representation: gaussian
  - grounder: rule
  - sampler: uniform
  - scorer: composite
  - selector: auto
  - planner: placo_ompl
  - robot: ur5e
  - task: apple_to_bowl
  - optional viewer: default  # the viewer plugin's settings (fgs_viewer): viewer.live=true during fgs run
  - log: none              # log=rerun: also write the episode as a rerun recording, RUN_DIR/episode.rrd (fgs_viewer)
  - optional experiment: null

# The pipeline's own settings (seed, num_candidates, detection.*, level_cameras.*, ...) are declared
# once, with their defaults, units and allowed ranges, in fgs_core.config.RootConfig; set them here
# only in a preset that changes them, or on the command line (`fgs run num_candidates=128`).

hydra:
  job:
    chdir: false
  run:
    dir: outputs/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    sweep_progress:  # jobs done / total on a terminal while a submitit sweep runs (fgs_core/app/sweep_progress.py)
      _target_: fgs_core.app.sweep_progress.SweepProgress
