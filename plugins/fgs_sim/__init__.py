"""fgs_sim: the simulated benchmark world of forecast-gs (``env=sim``).

``fgs_sim.env.SimEnv`` is a PyBullet table-top world with a suction-tool arm, calibrated RGB-D
cameras with a structured-light depth noise model and noisy detections, and the paper's
success test; ``fgs_sim.task`` validates the task files of ``conf/task``. ``config`` and
``plugin`` import nothing heavy.
"""
