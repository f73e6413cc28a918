"""``fgs calibrate``: camera extrinsics (``T_world_cam``) for cameras fixed to the table, from a
ChArUco board at a known pose, from hand-eye captures of a board held by the arm, or (one
camera, no board) from the table plane and a position and heading given by the user.
OpenCV (``pip install 'forecast-gs[calibrate]'``) is imported by the implementation only."""
