# Franka Emika Panda from pybullet_data with a suction tool on its hand: the TCP (the cup's tip)
# is 0.16 m along panda_hand's z axis, 5 cm beyond the closed fingertips, so the fingers stay
# clear of a rounded object's top (the grasp target panda_grasptarget, between the fingertips,
# is at 0.105 m: use that offset with gripper=parallel). What it does not set is the robot
# schema's (fgs_core.config.RobotConfig): base at the origin, suction, 1 rad/s, 2 rad/s^2.
defaults:
  - schema
  - _self_

name: panda
urdf: "pybullet_data:franka_panda/panda.urdf"
tool_frame: panda_hand
tcp_offset: [0.0, 0.0, 0.16]
arm_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
home: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
