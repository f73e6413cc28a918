"""``planner=ompl`` and ``planner=placo_ompl``: collision-free free moves with OMPL.

Both use the placo planner's grasps, IK waypoints and Cartesian lines near the object; the free
moves (approach: start to pre-grasp, transport: lift to pre-place with the object attached)
are planned in joint space with an OMPL geometric planner (RRTConnect by default) against the
reconstructed scene, simplified, then rechecked densely (``collision_resolution`` rad) with the
same checker before they are time-parameterised. ``ompl`` always plans; ``placo_ompl`` keeps the
straight joint line when it is collision-free and plans only when it is not. A path that fails
the dense recheck is never returned: the plan's status is then ``collision`` (or ``timeout``
when OMPL found nothing within ``time_limit_s``).
"""

from __future__ import annotations

import importlib.util
import time
from typing import Any, Mapping

import numpy as np

from fgs_core.errors import ConfigError
from fgs_planners.config import OmplPlannerConfig, PlacoOmplPlannerConfig
from fgs_planners.placo_planner import PlacoPlanner, PlanFailure

PLANNERS = ("RRTConnect", "RRT", "RRTstar", "InformedRRTstar", "PRM", "PRMstar", "KPIECE1", "BKPIECE1", "LBKPIECE1", "BITstar", "FMT", "BFMT", "AORRTC")

_SEEDED = False


_OMPL_MISSING = "planner=ompl needs OMPL: pip install forecast-gs[planning]"


def ompl_modules() -> tuple[Any, Any, Any]:
    """OMPL's ``base``, ``geometric`` and ``util`` modules, imported on first use (the planner
    is built without them); an ImportError naming the extra when OMPL is missing."""
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:  # pragma: no cover - only without the extra
        raise ImportError(_OMPL_MISSING) from exc
    return ob, og, ou


def _seed_ompl(seed: int) -> None:
    """OMPL's RNG can be seeded once per process, before its first use."""
    global _SEEDED
    if not _SEEDED:
        try:
            ompl_modules()[2].RNG.setSeed(int(seed) + 1)
        except Exception:  # already used: keep OMPL's own seed
            pass
        _SEEDED = True


class OmplPlanner(PlacoPlanner):
    """Placo waypoints joined by OMPL joint-space paths; see the module docstring."""

    name = "ompl"
    config_class = OmplPlannerConfig

    def __init__(self, robot: Mapping[str, Any] | Any = None, **options: Any) -> None:
        """``options``: the fields of ``config_class`` (``fgs_planners.config.OmplPlannerConfig``)."""
        if options.get("check_collisions") is False:
            raise ConfigError(f"planner={self.name} plans around obstacles: check_collisions cannot be false")
        super().__init__(robot, **options)
        o = self.options
        if importlib.util.find_spec("ompl") is None:  # found without importing it
            raise ImportError(_OMPL_MISSING)
        if o.ompl_planner not in PLANNERS:
            raise ConfigError(f"planner.ompl_planner={o.ompl_planner!r} is not available; choose one of: {', '.join(PLANNERS)}")
        # time_limit_s > 0, simplify_time_s >= 0, ompl_resolution > 0: the options' domains (fgs_planners.config)

    def _load(self) -> None:
        """The arm, and OMPL (quiet, seeded) with it: on first use, in the planning stage."""
        super()._load()
        _, og, ou = ompl_modules()
        if not hasattr(og, self.options.ompl_planner):
            valid = [p for p in PLANNERS if hasattr(og, p)]
            raise ConfigError(f"planner.ompl_planner={self.options.ompl_planner!r} is not in this OMPL; choose one of: {', '.join(valid)}")
        ou.setLogLevel(ou.LogLevel.LOG_WARN)
        _seed_ompl(self.options.seed)

    def _connect(self, checker, q_a: np.ndarray, q_b: np.ndarray, mode: str, name: str) -> tuple[np.ndarray, dict]:
        line = np.array([q_a, q_b])
        res = self.options.collision_resolution
        if not self.options.always_plan and checker.first_invalid(line, mode, res) is None:
            return line, {"method": "joint_line"}
        bad = checker.first_invalid(line[:1], mode, res)
        if bad is not None:
            raise PlanFailure("start_in_collision", f"the start of {name} collides", segment=name, **bad)
        bad = checker.first_invalid(line[1:], mode, res)
        if bad is not None:
            raise PlanFailure("goal_in_collision", f"the goal of {name} collides", segment=name, **bad)
        path, info = self._ompl(checker, q_a, q_b, mode, name)
        return path, info

    def _ompl(self, checker, q_a: np.ndarray, q_b: np.ndarray, mode: str, name: str) -> tuple[np.ndarray, dict]:
        ob, og, _ = ompl_modules()
        n = len(q_a)
        lo = np.maximum(self.model.lower, np.minimum(q_a, q_b) - self.options.joint_window)
        hi = np.minimum(self.model.upper, np.maximum(q_a, q_b) + self.options.joint_window)
        space = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        for i in range(n):
            bounds.setLow(i, float(lo[i]))
            bounds.setHigh(i, float(hi[i]))
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        buf = np.empty(n)

        def valid(state) -> bool:
            for i in range(n):
                buf[i] = state[i]
            return bool(checker.valid(buf, mode))  # OMPL needs a Python bool

        ss.setStateValidityChecker(valid)
        si = ss.getSpaceInformation()
        # OMPL's resolution is a fraction of the space's extent: plan with a step of
        # ``ompl_resolution`` rad, then recheck the result at ``collision_resolution``
        si.setStateValidityCheckingResolution(min(0.05, self.options.ompl_resolution / si.getMaximumExtent()))
        planner = getattr(og, self.options.ompl_planner)(si)
        ss.setPlanner(planner)
        start, goal = space.allocState(), space.allocState()
        for i in range(n):
            start[i] = float(q_a[i])
            goal[i] = float(q_b[i])
        ss.setStartAndGoalStates(start, goal)
        t0 = time.perf_counter()
        checks0 = checker.checks
        try:
            solved = ss.solve(self.options.time_limit_s)
            exact = bool(solved) and ss.haveExactSolutionPath()
            t_plan = time.perf_counter() - t0
            if not exact:
                raise PlanFailure("timeout", f"{self.options.ompl_planner} found no path for {name} within {self.options.time_limit_s} s",
                                  segment=name, ompl_time_s=t_plan)
            path = ss.getSolutionPath()
            raw = self._states(path, n)
            if self.options.simplify_time_s > 0:
                og.PathSimplifier(si).reduceVertices(path)
            simple = self._shortcut(checker, self._states(path, n), mode, time.perf_counter() + self.options.simplify_time_s)
        finally:
            ss.clear()
            del planner, ss, si, space, bounds, start, goal
        info = {"method": self.options.ompl_planner, "ompl_time_s": t_plan, "total_time_s": time.perf_counter() - t0,
                "raw_states": len(raw), "states": len(simple), "validity_checks": checker.checks - checks0}
        # dense revalidation with the exact checker: never trust the planner's own sampling
        for path, label in ((simple, "simplified"), (raw, "raw")):
            bad = checker.first_invalid(path, mode, self.options.collision_resolution)
            if bad is None:
                info["path"] = label
                return path, info
        raise PlanFailure("collision", f"the {name} path from {self.options.ompl_planner} fails the dense collision recheck", segment=name, **bad)

    def _shortcut(self, checker, path: np.ndarray, mode: str, deadline: float) -> np.ndarray:
        """Greedy shortcutting: from each kept vertex jump to the farthest vertex reachable by a
        collision-free straight joint segment (checked at ``ompl_resolution``)."""
        out = [path[0]]
        i = 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and time.perf_counter() < deadline:
                if checker.first_invalid(np.array([path[i], path[j]]), mode, self.options.ompl_resolution) is None:
                    break
                j -= 1
            if time.perf_counter() >= deadline:
                j = i + 1
            out.append(path[j])
            i = j
        return np.array(out)

    @staticmethod
    def _states(path, n: int) -> np.ndarray:
        return np.array([[path.getState(k)[i] for i in range(n)] for k in range(path.getStateCount())])


class PlacoOmplPlanner(OmplPlanner):
    """``placo_ompl``: straight joint lines where they are free, OMPL where they are not."""

    name = "placo_ompl"
    config_class = PlacoOmplPlannerConfig
