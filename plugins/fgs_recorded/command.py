"""``fgs capture``: write an env's observation as a capture folder that ``env=recorded`` reads back.

A Hydra command over ``conf/config.yaml``, like ``fgs run``. Imported by ``plugin.py`` when
``fgs`` starts, so it imports nothing heavy at module level.
"""

from __future__ import annotations

from typing import Any

from fgs_core.app.commands import choices, error, hydra_command, plugin_system, run_dir, save_plugins, validated
from fgs_core.errors import FgsError
from fgs_core.hookspecs import Command

HELP = "Write an env's observation (env=sim reset(seed)) as a capture folder that env=recorded reads back."
USAGE = ("fgs capture [--overwrite] [OVERRIDES...]   (task=... seed=... hydra.run.dir=OUT; +depth_scale=0.0001 metres per unit of the "
         "16-bit depth PNGs, the default; +depth_format=npy for lossless float32 depth; --overwrite: replace the capture "
         "that OUT holds already)")

OVERWRITE = "--overwrite"


def _task_capture(cfg: Any) -> None:
    """Reset the env for ``seed`` and write what it sees into the run directory as a capture
    folder (``capture.json``, rgb/, depth/, masks/), with the robot state and the instruction."""
    from omegaconf import OmegaConf

    from fgs_core.app.pipeline import instantiate_component

    try:
        from fgs_recorded.capture import write_capture
    except ImportError as exc:
        error(f"fgs capture needs the fgs_recorded plugin of forecast-gs ({exc})")
    system = plugin_system()
    out_dir = run_dir()
    save_plugins(out_dir, system)
    cfg = validated(cfg)
    task = OmegaConf.to_container(cfg.task, resolve=True) if cfg.get("task") is not None else None
    robot = OmegaConf.to_container(cfg.robot, resolve=True) if cfg.get("robot") is not None else None
    try:
        env = instantiate_component(cfg, "env", task=task, robot=robot)
    except FgsError as exc:
        error(str(exc))
    try:
        seed = int(cfg.seed)
        obs = env.reset(seed)
        instruction = cfg.get("instruction") or env.instruction(seed)
        scale = float(cfg.get("depth_scale", 1e-4) or 1e-4)  # 0.1 mm steps, up to 6.5 m
        depth_format = str(cfg.get("depth_format", "png"))  # png (16-bit) or npy (float32, lossless)
        if depth_format not in ("png", "npy"):
            error(f"depth_format={depth_format!r}: valid are png (16-bit PNG, scaled) and npy (float32 metres, lossless)")
        path = write_capture(
            obs,
            out_dir,
            instruction=str(instruction),
            task=(task or {}).get("name"),
            seed=seed,
            depth_scale=scale,
            depth_format=depth_format,
            extra={"source": f"fgs capture env={choices().get('env', '?')}"},
        )
    finally:
        getattr(env, "close", lambda: None)()
    print(f"wrote {path}: {len(obs.frames)} cameras, depth_scale {scale} m; instruction {instruction!r}")


def _refuse_existing(overwrite: bool):
    """The check before anything is written into the folder: a folder that holds a capture
    (``capture.json``) is refused unless ``--overwrite`` was given; with it, the old capture's
    manifest and images are removed first, so the folder never mixes two captures."""

    def check(cfg: Any, folder: str) -> None:
        import os
        import shutil

        from fgs_recorded.capture import MANIFEST

        manifest = os.path.join(folder, MANIFEST)
        if not os.path.lexists(manifest):
            return
        if not overwrite:
            raise FgsError(f"{folder} holds a capture already ({MANIFEST}); add {OVERWRITE} to replace it, "
                           "or write elsewhere (hydra.run.dir=...)")
        os.remove(manifest)
        for sub in ("rgb", "depth", "masks"):
            path = os.path.join(folder, sub)
            if os.path.isdir(path) and not os.path.islink(path):
                shutil.rmtree(path)

    return check


def _run(argv: list[str]) -> None:
    overwrite = OVERWRITE in argv
    argv = [a for a in argv if a != OVERWRITE]
    hydra_command(_task_capture, "capture", argv, usage=USAGE, description=HELP, lock="capture folder",
                  check=_refuse_existing(overwrite))


CAPTURE = Command(name="capture", help=HELP, run=_run)
