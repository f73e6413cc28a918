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

seed: 0                 # trial index; trial k of a task is seeded by k
instruction: null       # null: the task's template chosen by the seed
num_candidates: 64      # K, the number of forecast candidates
max_candidates: null    # when none of the K is feasible, draw as many again (doubling) up to this many in all; null: K only
max_plan_attempts: 5    # walk down the ranking until a candidate plans, at most this many
variant: default        # a label for this pipeline configuration in summaries and reports
save_images: true       # forecast.png and the evaluation camera's before/after images
save_scene: true        # scene.ply
save_detections: true   # detections.png (with save_images), when the detection stage ran (fgs_core/app/detection_image.py)
trials: 25              # fgs bench: number of trials (seeds first_seed .. first_seed+trials-1)
first_seed: 0
observation: null       # env=recorded: the capture folder or transforms.json to load
relations: {}           # kind -> parameters for every grounded relation of that kind: what "next to" means here,
                        # e.g. +relations.next_to.max_gap=0.06; the energy, the samplers' region and the record share them
                        # (a relation's own parameters, as an LLM may give, win); docs/relations.md
detection:              # the detector stage (fgs_core/app/detection.py, docs/perception.md)
  labels: []            # extra names the detector may give, beside the instruction's nouns and the task's names
  replace_existing: false  # true: detect on every frame, replacing masks that came with it
  names: null           # a names file of `fgs view RUN_DIR --name` (RUN_DIR/names.json): a person's names for the instances
  name_match_m: 0.04    # an entry names the instance whose centroid is nearest, within this many metres
level_cameras:          # re-level each camera's reported pose on the table plane before the scene is
  enabled: false        # built (its tilt and height; fgs_core/geometry/extrinsics.py, docs/real-robot.md)
  max_tilt_deg: 3.0     # a larger correction is refused: the camera keeps its pose, the record says why
  max_shift_m: 0.03
refine_cameras:         # then move each camera in x, y and yaw (fgs_core/geometry/alignment.py, docs/real-robot.md):
  enabled: false
  robot: true           # first against the arm it sees (the URDF at the captured joint state)
  views: true           # then the cameras the arm did not place, so that the views of the objects agree
  robot_geometry: null  # the URDF's geometry the cameras see: visual, collision; null: the env's (visual)
  robot_spacing_m: 0.005  # the arm's surface sampled about this finely
  max_shift_m: 0.03     # a larger correction is refused: the camera keeps its pose, the record says why
  max_yaw_deg: 3.0

hydra:
  job:
    chdir: false
  run:
    dir: outputs/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
