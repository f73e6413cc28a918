# Universal Robots UR5e (URDF and meshes from airo-models) with a suction tool on tool0.
name: ur5e
urdf: "airo:ur5e"
base_xyz: [0.0, 0.0, 0.0]
base_rpy: [0.0, 0.0, 0.0]
tool_frame: tool0
tcp_offset: [0.0, 0.0, 0.10]
arm_joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
home: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
gripper: suction
max_joint_velocity: 1.0
max_joint_acceleration: 2.0
