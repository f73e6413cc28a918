"""The episode's files, written by stage hooks (registered like any plugin).

The pipeline runs the stages; this module is the built-in recorder that writes what an episode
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
* after ``planning`` with a plan that succeeded: the trajectory (``trajectory.csv``/``.json``);
* after ``execution``: ``after.png`` (as ``before.png``).
"""

from __future__ import annotations

import contextlib
import os
from typing import Any

import numpy as np

from fgs_core.hookspecs import hookimpl
from fgs_core.interfaces import EvalCamera, ShowsOutcome
from fgs_core.errors import FgsError

__all__ = ["fgs_after_stage", "save_png"]


def save_png(image: np.ndarray, run_dir: str, name: str) -> str:
    """Write an RGB (H,W,3) uint8 image as ``run_dir/name``; returns ``name``."""
    from PIL import Image

    Image.fromarray(np.asarray(image, dtype=np.uint8)).save(os.path.join(run_dir, name))
    return name


def _option(context: dict, key: str) -> bool:
    cfg = context.get("config")
    return bool(cfg.get(key, True)) if cfg is not None else True


def _forecast_image(context: dict, forecast) -> None:
    if not _option(context, "save_images"):
        return
    from fgs_core.app.forecast_image import render_forecast_grid

    env, obs = context.get("env"), context.get("observation")
    camera = (env.eval_camera if isinstance(env, EvalCamera) else None) or obs.frames[0].camera
    with contextlib.suppress(NotImplementedError):
        render_forecast_grid(context["scene"], forecast, os.path.join(context["run_dir"], "forecast.png"), camera=camera)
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
            from fgs_core.app.detection_image import render_detections

            render_detections(result, os.path.join(run_dir, "detections.png"))
            files["detections"] = "detections.png"
        if _option(context, "save_scene"):  # the points `fgs view RUN_DIR --name` offers to add a missed object from
            from fgs_core.app.detection_image import write_observed_points

            write_observed_points(result, os.path.join(run_dir, "observed.ply"))
            files["observed"] = "observed.ply"
    elif stage == "representation" and _option(context, "save_scene"):
        path = os.path.join(run_dir, "scene.ply")
        tmp = os.path.join(run_dir, "scene.tmp.ply")
        try:
            result.export(tmp)
            os.replace(tmp, path)  # never a truncated scene.ply
            files["scene"] = "scene.ply"
        except NotImplementedError:
            pass
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.remove(tmp)
            raise FgsError(f"cannot write {path}: {exc.strerror or exc}; free space on that disk, write elsewhere "
                           "(hydra.run.dir=...) or save_scene=false") from None
    elif stage == "selection" and result is not None and result.selected is None:
        _forecast_image(context, result)
    elif stage == "planning":
        _forecast_image(context, context["forecast"])
        if result is not None and result.ok:
            from fgs_core.app.trajectory import write_trajectory

            paths = write_trajectory(result, os.path.join(run_dir, "trajectory"))
            files.update({k: os.path.basename(v) for k, v in paths.items()})
