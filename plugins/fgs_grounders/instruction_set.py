"""Instruction sets for measuring grounders: scenes written as data, instructions with the
expected answer, and the accuracy measurement shared by the tests and
``bench/bench_grounding.py``.

A set is a YAML file::

    scenes:
      apple_to_bowl:
        objects:
          - {id: apple_0, label: apple, shape: sphere, at: [0.45, 0.15], radius: 0.04, color: [0.8, 0.1, 0.1]}
          - {id: bowl_0, label: bowl, shape: bowl, at: [0.5, -0.12], diameter: 0.16, height: 0.06}
    instructions:
      - {scene: apple_to_bowl, text: "put the apple in the bowl", object: apple_0, reference: bowl_0, relation: inside}
      - {scene: apple_to_bowl, text: "put the banana in the bowl", error: true}

Shapes (metres, world frame, standing on the table z = 0): ``sphere`` (radius), ``box``
(size [x, y, z]), ``cylinder`` (diameter, height), ``bowl`` and ``cup`` (diameter, height:
containers), ``open_box`` (size: a container), ``tray`` (size: a container with low walls, or
``support: flat``), ``plate`` (diameter: flat), ``knife`` (size). ``support`` overrides the
support surface (``container``, ``flat`` or ``none``); ``labels`` adds label scores;
``synonyms`` lists other names of the label (put in ``scene.metadata["synonyms"]``).
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from fgs_core.errors import ConfigError, GroundingError
from fgs_core.types import Bounds, Scene, SceneObject, SupportSurface

__all__ = ["Case", "CaseResult", "load_instruction_set", "scene_from_spec", "evaluate"]

WORKSPACE = Bounds(lower=np.array([0.15, -0.45, -0.02]), upper=np.array([0.85, 0.45, 0.45]))
SHAPES = ("sphere", "box", "cylinder", "bowl", "cup", "open_box", "tray", "plate", "knife")


def _rect(cx: float, cy: float, sx: float, sy: float) -> np.ndarray:
    return np.array([[cx - sx / 2, cy - sy / 2], [cx + sx / 2, cy - sy / 2], [cx + sx / 2, cy + sy / 2], [cx - sx / 2, cy + sy / 2]])


def _circle(cx: float, cy: float, r: float, n: int = 16) -> np.ndarray:
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([cx + r * np.cos(th), cy + r * np.sin(th)], axis=1)


def _box_surface(rng, c, size, n=500) -> np.ndarray:
    size = np.asarray(size, dtype=float)
    p = rng.uniform(-0.5, 0.5, size=(n, 3))
    axis = rng.integers(0, 3, size=n)
    p[np.arange(n), axis] = rng.choice([-0.5, 0.5], size=n)
    return np.asarray(c, dtype=float) + p * size


def _open_container(rng, cx, cy, radius_or_size, height, round_: bool, n=700) -> np.ndarray:
    n_wall = int(n * 0.7)
    if round_:
        r = float(radius_or_size)
        th = rng.uniform(0, 2 * np.pi, n_wall)
        wall = np.stack([cx + r * np.cos(th), cy + r * np.sin(th), rng.uniform(0, height, n_wall)], axis=1)
        rr = r * np.sqrt(rng.uniform(0, 1, n - n_wall))
        th2 = rng.uniform(0, 2 * np.pi, n - n_wall)
        floor = np.stack([cx + rr * np.cos(th2), cy + rr * np.sin(th2), np.full(n - n_wall, 0.006)], axis=1)
    else:
        sx, sy = radius_or_size
        t = rng.uniform(0, 2 * (sx + sy), n_wall)
        x = np.where(t < sx, t, np.where(t < sx + sy, sx, np.where(t < 2 * sx + sy, 2 * sx + sy - t, 0.0)))
        y = np.where(t < sx, 0.0, np.where(t < sx + sy, t - sx, np.where(t < 2 * sx + sy, sy, 2 * (sx + sy) - t)))
        wall = np.stack([cx - sx / 2 + x, cy - sy / 2 + y, rng.uniform(0, height, n_wall)], axis=1)
        floor = np.stack(
            [cx + rng.uniform(-sx / 2, sx / 2, n - n_wall), cy + rng.uniform(-sy / 2, sy / 2, n - n_wall), np.full(n - n_wall, 0.006)], axis=1
        )
    return np.concatenate([wall, floor])


def _require(spec: Mapping, key: str, where: str) -> Any:
    if key not in spec:
        raise ConfigError(f"{where}: missing field {key!r}")
    return spec[key]


def scene_from_spec(spec: Mapping[str, Any], name: str = "scene", seed: int = 0) -> Scene:
    """A plain ``Scene`` of ``SceneObject``s (points, colours, support surfaces) from a scene
    description (see the module docstring). Deterministic for a seed."""
    rng = np.random.default_rng(seed)
    objects: list[SceneObject] = []
    offset = 0
    for k, o in enumerate(_require(spec, "objects", f"scene {name}")):
        where = f"scene {name}, object {k}"
        oid = str(_require(o, "id", where))
        label = str(_require(o, "label", where))
        shape = str(_require(o, "shape", where))
        cx, cy = (float(v) for v in _require(o, "at", where))
        supports: tuple[SupportSurface, ...] = ()
        if shape == "sphere":
            r = float(o.get("radius", 0.04))
            v = rng.normal(size=(400, 3))
            pts = np.array([cx, cy, r]) + r * v / np.linalg.norm(v, axis=1, keepdims=True)
        elif shape in ("box", "knife"):
            size = np.asarray(o.get("size", [0.05, 0.05, 0.05] if shape == "box" else [0.15, 0.025, 0.015]), dtype=float)
            pts = _box_surface(rng, [cx, cy, size[2] / 2], size)
            if o.get("support", "flat" if shape == "box" and size[2] > 0.01 else "none") == "flat":
                supports = (SupportSurface(polygon=_rect(cx, cy, size[0], size[1]), height=float(size[2]), kind="flat"),)
        elif shape == "cylinder":
            d, h = float(o.get("diameter", 0.08)), float(o.get("height", 0.1))
            th = rng.uniform(0, 2 * np.pi, 400)
            pts = np.stack([cx + d / 2 * np.cos(th), cy + d / 2 * np.sin(th), rng.uniform(0, h, 400)], axis=1)
        elif shape in ("bowl", "cup"):
            d = float(o.get("diameter", 0.16 if shape == "bowl" else 0.08))
            h = float(o.get("height", 0.06 if shape == "bowl" else 0.09))
            pts = _open_container(rng, cx, cy, d / 2, h, True)
            supports = (SupportSurface(polygon=_circle(cx, cy, d / 2 - 0.01), height=0.006, wall_height=h - 0.006, kind="container"),)
        elif shape in ("open_box", "tray"):
            size = np.asarray(o.get("size", [0.26, 0.2, 0.07] if shape == "open_box" else [0.28, 0.2, 0.025]), dtype=float)
            pts = _open_container(rng, cx, cy, size[:2], float(size[2]), False)
            supports = (SupportSurface(polygon=_rect(cx, cy, size[0] - 0.012, size[1] - 0.012), height=0.006, wall_height=float(size[2]) - 0.006, kind="container"),)
        elif shape == "plate":
            d = float(o.get("diameter", 0.22))
            rr = d / 2 * np.sqrt(rng.uniform(0, 1, 500))
            th = rng.uniform(0, 2 * np.pi, 500)
            pts = np.stack([cx + rr * np.cos(th), cy + rr * np.sin(th), rng.uniform(0.0, 0.015, 500)], axis=1)
            supports = (SupportSurface(polygon=_circle(cx, cy, d / 2), height=0.015, kind="flat"),)
        else:
            raise ConfigError(f"{where}: unknown shape {shape!r}; valid shapes: {', '.join(SHAPES)}")
        sup = o.get("support")
        if sup == "none":
            supports = ()
        elif sup == "flat" and shape in ("tray", "open_box", "bowl", "cup"):
            s0 = supports[0]
            supports = (SupportSurface(polygon=s0.polygon, height=s0.height, wall_height=0.0, kind="flat"),)
        elif sup not in (None, "flat", "container", "none"):
            raise ConfigError(f"{where}: support must be container, flat or none, got {sup!r}")
        color = np.asarray(o.get("color", [0.6, 0.6, 0.6]), dtype=float)
        cols = np.clip(color + rng.normal(0, 0.02, size=(len(pts), 3)), 0, 1)
        scores = {label: 1.0, **{str(a): float(v) for a, v in dict(o.get("labels", {})).items()}}
        objects.append(
            SceneObject(
                id=oid, label=label, points=pts, colors=cols, indices=np.arange(offset, offset + len(pts)),
                label_scores=scores, supports=supports,
            )
        )
        offset += len(pts)
    scene = Scene(objects=objects, background=None, workspace=WORKSPACE, table_height=0.0)
    # Synonyms per label, as a simulator task declares them (``Observation.metadata["synonyms"]``
    # carried into the scene's metadata by the representation).
    scene.metadata = {"synonyms": {str(o["label"]): list(o["synonyms"]) for o in spec["objects"] if o.get("synonyms")}}
    return scene


@dataclass(frozen=True)
class Case:
    """One instruction with its expected grounding (or ``error``: it must fail)."""

    scene: str
    text: str
    object: str | None = None
    reference: str | None = None
    relation: str | None = None
    error: bool = False
    tags: tuple[str, ...] = ()


@dataclass
class CaseResult:
    case: Case
    ok: bool
    seconds: float
    got: dict = field(default_factory=dict)
    message: str = ""


def load_instruction_set(path: str | Path) -> tuple[dict[str, Scene], list[Case]]:
    """Read a set: its scenes (built) and its cases, validated."""
    import yaml

    path = Path(path)
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or "scenes" not in data or "instructions" not in data:
        raise ConfigError(f"{path}: needs top-level 'scenes' and 'instructions'")
    scenes = {name: scene_from_spec(spec, name) for name, spec in data["scenes"].items()}
    cases: list[Case] = []
    for k, c in enumerate(data["instructions"]):
        where = f"{path}: instructions[{k}]"
        scene = str(_require(c, "scene", where))
        if scene not in scenes:
            raise ConfigError(f"{where}: unknown scene {scene!r}; scenes: {', '.join(scenes)}")
        err = bool(c.get("error", False))
        if not err:
            for key in ("object", "reference", "relation"):
                _require(c, key, where)
            ids = {o.id for o in scenes[scene].objects}
            for key in ("object", "reference"):
                if c[key] not in ids:
                    raise ConfigError(f"{where}: {key} {c[key]!r} is not in scene {scene!r} ({', '.join(sorted(ids))})")
        cases.append(
            Case(scene=scene, text=str(_require(c, "text", where)), object=c.get("object"), reference=c.get("reference"),
                 relation=c.get("relation"), error=err, tags=tuple(c.get("tags", ())))
        )
    return scenes, cases


def evaluate(grounder: Any, scenes: Mapping[str, Scene], cases: Iterable[Case]) -> list[CaseResult]:
    """Ground every case; a positive case is right when the moved object, the first
    reference and the first relation's kind match, a negative one when ``GroundingError``
    is raised. Other exceptions count as wrong (with the message)."""
    out: list[CaseResult] = []
    for case in cases:
        t = time.perf_counter()
        try:
            spec = grounder.ground(case.text, scenes[case.scene])
            dt = time.perf_counter() - t
            first = spec.relations[0] if spec.relations else None
            got = {"object": spec.object_id, "reference": spec.reference_id, "relation": first.kind if first else None}
            if case.error:
                out.append(CaseResult(case, False, dt, got, "expected a GroundingError"))
            else:
                ok = got == {"object": case.object, "reference": case.reference, "relation": case.relation}
                out.append(CaseResult(case, ok, dt, got, "" if ok else "wrong grounding"))
        except GroundingError as e:
            dt = time.perf_counter() - t
            out.append(CaseResult(case, case.error, dt, {"error": str(e)}, str(e)))
        except Exception as e:  # a crash is a wrong answer, reported
            dt = time.perf_counter() - t
            out.append(CaseResult(case, False, dt, {"exception": repr(e)}, repr(e)))
    return out


def summarize(results: list[CaseResult]) -> dict:
    """Accuracy overall and on positive/negative cases, and the median time per instruction."""
    pos = [r for r in results if not r.case.error]
    neg = [r for r in results if r.case.error]
    return {
        "cases": len(results),
        "accuracy": sum(r.ok for r in results) / max(1, len(results)),
        "positive_cases": len(pos),
        "positive_accuracy": sum(r.ok for r in pos) / max(1, len(pos)),
        "negative_cases": len(neg),
        "negatives_rejected": sum(r.ok for r in neg) / max(1, len(neg)),
        "median_ms": 1000 * statistics.median([r.seconds for r in results]) if results else 0.0,
        "p90_ms": 1000 * sorted(r.seconds for r in results)[int(0.9 * (len(results) - 1))] if results else 0.0,
        "max_ms": 1000 * max((r.seconds for r in results), default=0.0),
    }
