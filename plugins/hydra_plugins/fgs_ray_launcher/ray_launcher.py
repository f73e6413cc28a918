"""``hydra/launcher=fgs_ray``: each job of a multirun is one Ray task.

Hydra's own ``hydra-ray-launcher`` pins ``cloudpickle<3`` (1.2.x) or ``hydra-core>=1.4`` (1.4
release candidates), so it cannot be installed beside hydra-core 1.3.8 and joblib 1.6 (which
needs cloudpickle>=3). This launcher does what its local ``ray`` launcher does, with Ray itself
(the ``cluster`` extra):

- ``init``: the keyword arguments of ``ray.init``. ``address: null`` starts a Ray on this
  machine for the sweep and stops it after; ``address: auto`` (on a node of a running Ray
  cluster) or ``ray://HEAD:10001`` joins that cluster, which is left running.
- ``remote``: the options of each job's Ray task (``num_cpus``, ``memory``, ``resources``...).

Null values are left out, so Ray's defaults apply. Ray validates both sets of names before a
job starts (``check()``: the launcher's dry path).
"""

# No `from __future__ import annotations`: Hydra's plugin scan runs this module before it is in
# sys.modules, where dataclasses cannot resolve string annotations.
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Optional, Sequence

from hydra.core.config_store import ConfigStore
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, configure_log, filter_overrides, run_job, setup_globals
from hydra.errors import CompactHydraException
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf, open_dict

log = logging.getLogger(__name__)


@dataclass
class RayInitConf:
    address: Optional[str] = None  # null: a Ray of this machine's own; auto / ray://HEAD:10001: a running cluster
    num_cpus: Optional[int] = None  # a local Ray only: how many jobs run at once (null: all cores)
    object_store_memory: Optional[int] = None  # a local Ray only, bytes (null: Ray's 30 % of memory)
    include_dashboard: Optional[bool] = None
    namespace: Optional[str] = None


@dataclass
class RayRemoteConf:
    num_cpus: Optional[float] = 1  # cores reserved for each job
    num_gpus: Optional[float] = None
    memory: Optional[int] = None  # bytes reserved for each job
    max_retries: Optional[int] = None  # a job whose worker died is rerun (Ray's default: 3); fgs bench resumes it
    resources: Optional[Dict[str, float]] = None  # custom resources, e.g. {cpu_node: 1}


@dataclass
class FgsRayLauncherConf:
    _target_: str = "hydra_plugins.fgs_ray_launcher.ray_launcher.RayLauncher"
    init: RayInitConf = field(default_factory=RayInitConf)
    remote: RayRemoteConf = field(default_factory=RayRemoteConf)


ConfigStore.instance().store(group="hydra/launcher", name="fgs_ray", node=FgsRayLauncherConf, provider="forecast-gs")


def _given(options: Any) -> Dict[str, Any]:
    if OmegaConf.is_config(options):
        options = OmegaConf.to_container(options, resolve=True)
    return {k: v for k, v in dict(options or {}).items() if v is not None}


class RayLauncherError(CompactHydraException):
    """Printed by Hydra as its one-line message, without a traceback."""


class RayNotInstalled(RayLauncherError, ImportError):
    """fgs adds the line that names the extra to install."""


class JobFailed(RayLauncherError):
    """A job of the sweep stopped with an error (printed by the job)."""


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise RayNotInstalled(f"hydra/launcher=fgs_ray needs Ray, which is not installed ({exc})") from None
    return ray


def check(init: Dict[str, Any], remote: Dict[str, Any]) -> None:
    """Ray's own checks of the option names and values, without starting or joining a Ray:
    ``ray.init``'s signature for ``init``, ``ray.remote`` for ``remote``. Raises a
    ``RayLauncherError`` that says which option is wrong."""
    import inspect

    ray = _import_ray()
    known = set(inspect.signature(ray.init).parameters) - {"kwargs"}
    unknown = sorted(set(init) - known)
    if unknown:
        raise RayLauncherError(f"hydra.launcher.init: ray.init takes no {', '.join(unknown)} (it takes {', '.join(sorted(known))})")
    try:
        _remote(ray, remote)
    except (TypeError, ValueError) as exc:
        raise RayLauncherError(f"hydra.launcher.remote: {exc}") from None


def _remote(ray: Any, options: Dict[str, Any]) -> Any:
    return ray.remote(**options)(_execute_job) if options else ray.remote(_execute_job)


def _execute_job(idx: int, overrides: Sequence[str], hydra_context: HydraContext, config: DictConfig,
                 task_function: TaskFunction, singleton_state: Dict[Any, Any]) -> JobReturn:
    """One job, in a Ray worker: the sweep config of ``overrides``, run as Hydra runs a job."""
    from hydra.core.hydra_config import HydraConfig

    setup_globals()
    Singleton.set_state(singleton_state)
    sweep_config = hydra_context.config_loader.load_sweep_config(config, list(overrides))
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
    HydraConfig.instance().set_config(sweep_config)

    def task(cfg: DictConfig) -> Any:
        # fgs's one-line errors exit; in a worker that would be a crash that Ray retries. As an
        # exception it is the job's failure, which Hydra raises once every job has ended.
        try:
            return task_function(cfg)
        except SystemExit as exc:
            if exc.code in (0, None):
                return None
            raise JobFailed(f"job #{idx} ({' '.join(filter_overrides(overrides))}) stopped with exit status {exc.code}; "
                            "its error is printed above") from None

    return run_job(hydra_context=hydra_context, config=sweep_config, task_function=task,
                   job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")


class RayLauncher(Launcher):
    def __init__(self, init: Any = None, remote: Any = None) -> None:
        self.init = _given(init)
        self.remote = _given(remote)
        self.config: Optional[DictConfig] = None
        self.task_function: Optional[TaskFunction] = None
        self.hydra_context: Optional[HydraContext] = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.config, self.task_function, self.hydra_context = config, task_function, hydra_context

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        assert self.config is not None and self.task_function is not None and self.hydra_context is not None
        ray = _import_ray()
        check(self.init, self.remote)
        setup_globals()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        log.info(f"Ray ({self.init.get('address') or 'local'}) is launching {len(job_overrides)} jobs, sweep output dir: {sweep_dir}")
        for idx, overrides in enumerate(job_overrides):
            log.info(f"\t#{initial_job_idx + idx} : {' '.join(filter_overrides(overrides))}")
        started = not ray.is_initialized()
        if started:
            ray.init(**self.init)
        try:
            job = _remote(ray, self.remote)
            state = Singleton.get_state()
            refs = [job.remote(initial_job_idx + idx, list(overrides), self.hydra_context, self.config, self.task_function, state)
                    for idx, overrides in enumerate(job_overrides)]
            try:
                return ray.get(refs)
            except ray.exceptions.RayTaskError as exc:
                cause = exc.cause if isinstance(exc.cause, BaseException) else exc
                raise RayLauncherError(str(cause).strip().splitlines()[-1] if str(cause).strip() else repr(cause)) from None
        finally:
            if started:
                ray.shutdown()
