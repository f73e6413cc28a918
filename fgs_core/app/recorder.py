"""The episode's files, written by stage hooks (registered like any plugin).

The episode runner (``fgs_core.app.pipeline.Episode``) runs the stages and registers this
module on the plugin system it runs with (``install``, under the name ``NAME``;
``system.pm.set_blocked(NAME)`` beforehand turns it off). It is the built-in recorder that writes what an episode
leaves in its run directory, on ``fgs_after_stage`` as pytest's terminal reporter reports on
its hooks. A recorder of your own (a dataset writer, a rerun recording) implements the same
hook in a plugin; it finds the run directory in ``context["run_dir"]`` and adds what it writes
to ``context["files"]`` (name -> path relative to the run directory), which becomes
``EpisodeResult.files``.

Written here, into ``context["run_dir"]``:

* after ``observe``: ``before.png``, the env's evaluation image (``save_images``, an env that
  ``ShowsOutcome``);
* after ``detection``, when the stage ran (frames came without masks): ``detections.png``, each
  view with the instances' masks, labels, the table outline and the dropped points
  (``save_images`` and ``save_detections``; ``fgs_core.app.detection_image``), and
  ``observed.ply``, the observation's points with the instance of each, one per 4 mm voxel
  (``save_scene``: what ``fgs view RUN_DIR --name`` offers to add a missed object from);
* after ``representation``: ``scene.ply`` (``save_scene``; a scene that cannot export skips it);
* after ``selection`` with no candidate selected, and after ``planning``: ``forecast.png``, the
  ranked candidates drawn from the env's evaluation camera, else the first view
  (``save_images``);
* after ``planning``: ``forecast.ply``, the chosen forecast (the task-completed scene: the
  scene with the moved object at the candidate that was planned, else the selected one) in the
  scene's own format, a standard 3DGS PLY for Gaussians, a point cloud for the point cloud
  (``save_scene``; ``EpisodeResult.files["forecast_scene"]``);
* after ``planning`` with a plan that succeeded: the trajectory (``trajectory.csv``/``.json``);
* after ``execution``: ``after.png`` (as ``before.png``).
"""

from __future__ import annotations

import contextlib
import os
import sys
from typing import Any

import numpy as np

from fgs_core.app.atomic import replace_with
from fgs_core.app.detection_image import render_detections, write_observed_points
from fgs_core.app.forecast_image import render_forecast_grid
from fgs_core.app.trajectory import write_trajectory
from fgs_core.hookspecs import hookimpl
from fgs_core.interfaces import EvalCamera, ShowsOutcome

__all__ = ["NAME", "install", "fgs_after_stage", "save_png"]

NAME = "fgs_core.app.recorder"


def install(system: Any) -> None:
    """Register this recorder on ``system``'s plugin manager, once. Its hook runs first
    (``tryfirst``) whenever it was registered; a name blocked with ``system.pm.set_blocked(NAME)``
    stays unregistered."""
    pm = system.pm
    if pm.get_plugin(NAME) is None and not pm.is_blocked(NAME):
        pm.register(sys.modules[__name__], name=NAME)

_ADVICE_IMAGES = "or save_images=false"


def save_png(image: np.ndarray, run_dir: str, name: str) -> str:
    """Write an RGB (H,W,3) uint8 image as ``run_dir/name`` (whole: ``fgs_core.app.atomic``);
    returns ``name``."""
    from PIL import Image

    im = Image.fromarray(np.asarray(image, dtype=np.uint8))
    replace_with(os.path.join(run_dir, name), im.save, advice=_ADVICE_IMAGES)
    return name


def _option(context: dict, key: str) -> bool:
    cfg = context.get("config")
    return bool(cfg.get(key, True)) if cfg is not None else True


def _export(scene, run_dir: str, name: str) -> bool:
    """Write ``scene`` as ``run_dir/name`` whole (``fgs_core.app.atomic.replace_with``: never a
    truncated PLY); False when the scene cannot export."""
    try:
        replace_with(os.path.join(run_dir, name), scene.export, advice="or save_scene=false")
        return True
    except NotImplementedError:
        return False


def _forecast_scene(context: dict, forecast) -> None:
    """``forecast.ply``: the scene with the moved object at the chosen candidate."""
    if not _option(context, "save_scene") or forecast is None or forecast.selected is None:
        return
    cand = forecast.candidates[forecast.selected]
    try:
        moved = context["scene"].transform(cand.object_id, cand.T)
    except NotImplementedError:
        return
    if _export(moved, context["run_dir"], "forecast.ply"):
        context["files"]["forecast_scene"] = "forecast.ply"


def _forecast_image(context: dict, forecast) -> None:
    if not _option(context, "save_images"):
        return
    env, obs = context.get("env"), context.get("observation")
    camera = (env.eval_camera if isinstance(env, EvalCamera) else None) or obs.frames[0].camera
    with contextlib.suppress(NotImplementedError):
        replace_with(os.path.join(context["run_dir"], "forecast.png"),
                     lambda tmp: render_forecast_grid(context["scene"], forecast, tmp, camera=camera), advice=_ADVICE_IMAGES)
        context["files"]["forecast"] = "forecast.png"


@hookimpl(tryfirst=True)  # before other plugins' hooks: they find this stage's files
def fgs_after_stage(stage: str, result: Any, context: dict, elapsed_s: float) -> None:
    run_dir, files, env = context.get("run_dir"), context.get("files"), context.get("env")
    if run_dir is None or files is None:
        return
    if stage in ("observe", "execution") and _option(context, "save_images") and isinstance(env, ShowsOutcome):
        name = "before.png" if stage == "observe" else "after.png"
        files[name[:-4]] = save_png(env.eval_image(), run_dir, name)
    elif stage == "detection" and context.get("detection") is not None and result is not None:
        if _option(context, "save_images") and _option(context, "save_detections"):
            replace_with(os.path.join(run_dir, "detections.png"), lambda tmp: render_detections(result, tmp), advice=_ADVICE_IMAGES)
            files["detections"] = "detections.png"
        if _option(context, "save_scene"):  # the points `fgs view RUN_DIR --name` offers to add a missed object from
            write_observed_points(result, os.path.join(run_dir, "observed.ply"))  # whole, as every file here
            files["observed"] = "observed.ply"
    elif stage == "representation" and _option(context, "save_scene"):
        if _export(result, run_dir, "scene.ply"):
            files["scene"] = "scene.ply"
    elif stage == "selection" and result is not None and result.selected is None:
        _forecast_image(context, result)
    elif stage == "planning":
        _forecast_image(context, context["forecast"])
        _forecast_scene(context, context["forecast"])
        if result is not None and result.ok:
            paths = write_trajectory(result, os.path.join(run_dir, "trajectory"))
            files.update({k: os.path.basename(v) for k, v in paths.items()})
