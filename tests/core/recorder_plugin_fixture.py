"""A recorder plugin for tests/core/test_recorder.py: it writes one file per episode and notes
which files the built-in recorder had written when each stage's hook reached it."""

import json
import os

from fgs_core.hookspecs import hookimpl

SEEN: dict = {}


@hookimpl
def fgs_after_stage(stage, result, context, elapsed_s):
    SEEN[stage] = sorted(context["files"])
    if stage == "execution":
        with open(os.path.join(context["run_dir"], "stages.json"), "w") as f:
            json.dump(SEEN, f)
        context["files"]["stages"] = "stages.json"
