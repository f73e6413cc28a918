"""fgs_rekep: a ReKep-style baseline in the forecast-gs harness.

Keypoints are proposed on the moved object and on the reference from the reconstructed scene,
the grounded relations are compiled into keypoint constraint costs (data, never code), and
one subgoal is solved by optimising the object's (equivalently the grasped end effector's)
pose with a global then a local stage. There is no candidate set and no evaluation of a
rendered final state: that is the difference to Forecast-GS that the paper measures.
"""
