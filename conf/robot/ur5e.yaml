# Universal Robots UR5e (URDF and meshes from airo-models) with a suction tool on tool0: the
# defaults of the robot schema (fgs_core.config.RobotConfig), declared there once.
defaults:
  - schema
  - _self_
