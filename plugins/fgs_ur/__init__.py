"""fgs_ur: a Universal Robots arm as an env (ur-rtde), with a dry run that checks a plan against the joint limits."""
