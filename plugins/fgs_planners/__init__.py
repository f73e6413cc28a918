"""fgs_planners: motion planning from a selected forecast to a timed arm trajectory.

Planners (kind ``planner``): ``placo`` (grasps from the reconstructed points, placo IK, Cartesian
lines, collision validation), ``ompl`` (OMPL joint-space paths for every free move) and
``placo_ompl`` (straight joint lines where free, OMPL where not). See docs/planning.md.
Importing this package imports nothing heavy; the implementations import placo, pinocchio,
python-fcl and OMPL.
"""
