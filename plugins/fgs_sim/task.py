"""Tasks as data: the schema of ``conf/task/*.yaml``, its validation and the seeded initial scene.

A task dict (from Hydra, or ``load_task_file``) is checked field by field; every error is a
``ConfigError`` that names the task, its file and the dotted field. Nothing here imports
pybullet or trimesh. Units: metres, kilograms, degrees where a key ends in ``_deg``.
"""

from __future__ import annotations

import difflib
import math
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.geometry.placement import footprint_clearance
from fgs_core.relations import relation_kinds, resolve_params
from fgs_core.types import Relation

__all__ = [
    "judged_relations",
    "ObjectSpec",
    "TaskDef",
    "SHAPE_KINDS",
    "ROLES",
    "parse_task",
    "load_task_file",
    "task_file_for",
    "placed_footprint",
]

ROLES = ("manipulated", "reference", "distractor")


def judged_relations() -> list[str]:
    """The registered relation kinds a task may name as its goal: those with a success test."""
    return [k for k, v in relation_kinds().items() if v.holds is not None]

# kind -> (required params, optional params with defaults); all lengths in metres.
SHAPE_KINDS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "sphere": (("radius",), {}),
    "apple": (("radius",), {"squash": 0.9, "flat_bottom": 0.25}),
    "ellipsoid": (("radii",), {"flat_bottom": 0.2}),
    "box": (("size",), {"top_layer_height": 0.0, "top_layer_color": None}),
    "cylinder": (("radius", "height"), {}),
    "knife": (("length", "width", "height"), {"blade_length": 0.03, "blade_color": [0.75, 0.77, 0.8]}),
    "bowl": (("diameter", "height"), {"wall": 0.006, "floor_diameter": None, "segments": 20}),
    "open_box": (("size",), {"wall": 0.005, "floor": 0.005}),
    "mesh": (("file",), {"scale": 1.0, "collision": "auto", "vhacd": None, "interior": None}),
    "compound": (("parts",), {"interior": None}),
}
CONTAINER_KINDS = ("bowl", "open_box")  # and any mesh or compound that declares an interior
MESH_COLLISIONS = ("auto", "hull", "vhacd")
# the parts of a compound: PyBullet's primitives, each at a pose in the compound's frame
PART_KINDS: dict[str, tuple[str, ...]] = {"box": ("size",), "cylinder": ("radius", "height"), "sphere": ("radius",)}
PART_FIELDS_OPTIONAL: dict[str, Any] = {"pos": [0.0, 0.0, 0.0], "rpy_deg": [0.0, 0.0, 0.0], "color": None}
INTERIOR_FIELDS: dict[str, Any] = {"center": [0.0, 0.0], "radius": None, "half_extents": None}

TOP_FIELDS_REQUIRED = ("name", "objects", "instructions", "target")
TOP_FIELDS_OPTIONAL: dict[str, Any] = {
    "description": "",
    "distractors": True,
    "keep_out": 0.03,
    "max_placement_tries": 200,
    "success": {},
    "workspace": {"lower": [0.2, -0.4, 0.0], "upper": [0.8, 0.4, 0.4]},
    "vocabulary": [],
    "goals": None,  # several goals: a list of targets (fgs_sim.goals), the first is `target`
    "start_on": {},  # object -> the object it starts on top of (fgs_sim.goals), e.g. a cup on a coaster
}
OBJECT_FIELDS_REQUIRED = ("role", "shape")
OBJECT_FIELDS_OPTIONAL: dict[str, Any] = {
    "label": None,
    "synonyms": [],
    "color": [0.6, 0.6, 0.6],
    "mass": 0.1,
    "friction": 0.8,
    "rolling_friction": 0.001,
    "spinning_friction": 0.001,
    "restitution": 0.0,
    "placement": None,
}
PLACEMENT_FIELDS = {"x": None, "y": None, "yaw_deg": [-180.0, 180.0]}
TARGET_FIELDS_REQUIRED = ("object", "relation", "reference")
TARGET_FIELDS_OPTIONAL: dict[str, Any] = {"region": {}, "params": {}}
REGION_FIELDS: dict[str, Any] = {
    "margin": 0.005,  # shrink the derived region's footprint by this much
    "kind": None,  # explicit region: "cylinder" or "box" in the reference's frame
    "center": [0.0, 0.0],
    "radius": None,
    "half_extents": None,
    "z_range": None,  # [z_min, z_max] in the reference's frame
}
SUCCESS_FIELDS: dict[str, Any] = {
    "fully_inside": True,  # every vertex of the object within the region's footprint (+ tolerance)
    "footprint_tolerance": 0.01,
    "rim_tolerance": 0.01,  # inside: the object's centre may rise this far above the rim
    "on_height_tolerance": 0.015,  # on: the object's lowest point within this of the surface
    "max_displacement": 0.005,  # stability: metres over the settle window
    "max_rotation_deg": 5.0,
    "max_speed": 0.02,  # m/s at the end of the window
    "max_tilt_deg": None,  # upright: the object's own vertical within this of the world's (null: not judged)
    "exclusive": False,  # only this object: no other object of the task ends meeting the goal too
}


def task_file_for(name: str | None) -> str | None:
    """The file a task of this name was read from: the first ``task/<name>.yaml`` on the running
    Hydra app's config search path (the shipped ``conf/``, then ``hydra.searchpath``; a
    ``task=path/to/file.yaml`` override is put on it by ``fgs``), with links resolved, else the
    shipped ``conf/task/<name>.yaml``; None when there is none."""
    if not name:
        return None
    bases: list[str] = []
    chosen = None  # the task file the running app composed (task=<stem>): first, when it holds this task
    try:
        from hydra.core.hydra_config import HydraConfig

        chosen = HydraConfig.get().runtime.choices.get("task")
        for src in HydraConfig.get().runtime.config_sources:
            if src.schema == "file":
                bases.append(src.path)
            elif src.schema == "pkg":
                import importlib

                mod = importlib.import_module(src.path.replace("/", "."))
                bases.append(os.path.dirname(mod.__file__))
    except Exception:  # outside a Hydra app (a test, a script): the shipped configs
        pass
    try:
        import fgs_conf  # the installed conf/ package

        bases.append(os.path.dirname(fgs_conf.__file__))
    except Exception:  # pragma: no cover - running from a source tree without install
        bases.append(os.path.join(os.path.dirname(__file__), "..", "..", "conf"))
    import glob

    import yaml

    if chosen and chosen != name:  # task=path/to/file.yaml whose task keeps a shipped task's name
        for base in bases:
            path = os.path.join(base, "task", f"{chosen}.yaml")
            try:
                with open(path) as f:
                    if (yaml.safe_load(f) or {}).get("name") == name:
                        return os.path.realpath(path)
            except (OSError, AttributeError, yaml.YAMLError):
                continue
    for base in bases:
        path = os.path.join(base, "task", f"{name}.yaml")
        if os.path.isfile(path):
            return os.path.realpath(path)

    for base in bases:  # a file whose stem is not the task's name (task=path/to/any_name.yaml)
        for path in sorted(glob.glob(os.path.join(base, "task", "*.yaml"))):
            try:
                with open(path) as f:
                    data = yaml.safe_load(f)
            except Exception:
                continue
            if isinstance(data, Mapping) and data.get("name") == name:
                return os.path.realpath(path)
    return None


@dataclass(frozen=True)
class ObjectSpec:
    """One object of a task; ``shape`` is the validated shape dict (``kind`` plus params)."""

    name: str
    role: str
    shape: Mapping[str, Any]
    label: str
    synonyms: tuple[str, ...]
    color: tuple[float, float, float, float]
    mass: float
    friction: float
    rolling_friction: float
    spinning_friction: float
    restitution: float
    placement: Mapping[str, Any]


@dataclass(frozen=True)
class TaskDef:
    """A validated task. ``objects`` are the active ones (distractors filtered), in file order."""

    name: str
    source: str
    description: str
    objects: tuple[ObjectSpec, ...]
    all_objects: tuple[ObjectSpec, ...]
    instructions: tuple[str, ...]
    target_object: str
    relation: str
    reference: str
    region: Mapping[str, Any]
    success: Mapping[str, Any]
    keep_out: float
    max_placement_tries: int
    workspace_lower: np.ndarray
    workspace_upper: np.ndarray
    vocabulary: tuple[str, ...] = field(default=())
    relation_params: Mapping[str, Any] = field(default_factory=dict)
    start_on: Mapping[str, str] = field(default_factory=dict)  # object -> the object it starts on top of (fgs_sim.goals)
    goals: tuple[Mapping[str, Any], ...] = ()  # several goals: each {object, relation, reference, relation_params, region} (fgs_sim.goals)

    def object(self, name: str) -> ObjectSpec:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)

    @property
    def labels(self) -> dict[str, str]:
        return {o.name: o.label for o in self.objects}


class _Ctx:
    """Builds error messages that name the task, its file and the field."""

    def __init__(self, name: str, source: str) -> None:
        self.name = name
        self.source = source

    def error(self, path: str, msg: str) -> ConfigError:
        from fgs_core.validation import printable

        where = f"task {printable(self.name)!r}" + (f" ({self.source})" if self.source else "")
        return ConfigError(printable(f"{where}: field '{path}': {msg}" if path else f"{where}: {msg}"))

    def check_fields(self, d: Any, path: str, required: Sequence[str], optional: Mapping[str, Any]) -> dict:
        if not isinstance(d, Mapping):
            raise self.error(path, f"must be a mapping, got {type(d).__name__} {d!r}")
        known = list(required) + list(optional)
        for k in d:
            if k not in known:
                close = difflib.get_close_matches(str(k), known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise self.error(f"{path}.{k}" if path else str(k), f"unknown field{hint}; valid fields: {', '.join(known)}")
        for k in required:
            if k not in d or d[k] is None:
                raise self.error(f"{path}.{k}" if path else k, "missing (required)")
        out = {k: v for k, v in optional.items()}
        out.update(dict(d))
        return out

    def number(self, v: Any, path: str, lo: float | None = None, hi: float | None = None, positive: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(path, f"must be a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.error(path, f"must be finite, got {v!r}")
        if positive and v <= 0:
            raise self.error(path, f"must be > 0, got {v}")
        if lo is not None and v < lo:
            raise self.error(path, f"must be >= {lo}, got {v}")
        if hi is not None and v > hi:
            raise self.error(path, f"must be <= {hi}, got {v}")
        return v

    def vector(self, v: Any, path: str, n: int | Sequence[int], positive: bool = False) -> list[float]:
        ns = (n,) if isinstance(n, int) else tuple(n)
        if isinstance(v, (str, bytes)) or not isinstance(v, Sequence) or len(v) not in ns:
            raise self.error(path, f"must be a list of {' or '.join(map(str, ns))} numbers, got {v!r}")
        return [self.number(x, f"{path}[{i}]", positive=positive) for i, x in enumerate(v)]

    def interval(self, v: Any, path: str) -> list[float]:
        lo, hi = self.vector(v, path, 2)
        if lo > hi:
            raise self.error(path, f"must be [low, high] with low <= high, got {v!r}")
        return [lo, hi]


def _to_plain(d: Any) -> Any:
    """OmegaConf containers -> plain Python (without importing omegaconf when not needed)."""
    mod = type(d).__module__
    if mod.startswith("omegaconf"):
        from omegaconf import OmegaConf

        return OmegaConf.to_container(d, resolve=True)
    return d


def _parse_interior(ctx: _Ctx, it: Any, path: str) -> dict:
    """A declared container interior: ``kind`` cylinder (``radius``) or box (``half_extents``),
    ``center``, ``z_floor`` and ``z_rim``, in the shape's own coordinates."""
    d = ctx.check_fields(it, path, ("kind", "z_floor", "z_rim"), INTERIOR_FIELDS)
    if d["kind"] not in ("cylinder", "box"):
        raise ctx.error(f"{path}.kind", f"unknown interior kind {d['kind']!r}; valid: cylinder, box")
    out: dict[str, Any] = {"kind": d["kind"], "center": ctx.vector(d["center"], f"{path}.center", 2)}
    out["z_floor"] = ctx.number(d["z_floor"], f"{path}.z_floor")
    out["z_rim"] = ctx.number(d["z_rim"], f"{path}.z_rim")
    if out["z_rim"] <= out["z_floor"]:
        raise ctx.error(f"{path}.z_rim", f"must be above z_floor ({out['z_floor']}), got {out['z_rim']}")
    if d["kind"] == "cylinder":
        if d["radius"] is None:
            raise ctx.error(f"{path}.radius", "missing (required for a cylinder interior)")
        out["radius"] = ctx.number(d["radius"], f"{path}.radius", positive=True)
    else:
        if d["half_extents"] is None:
            raise ctx.error(f"{path}.half_extents", "missing (required for a box interior)")
        out["half_extents"] = ctx.vector(d["half_extents"], f"{path}.half_extents", 2, positive=True)
    return out


def _parse_parts(ctx: _Ctx, parts: Any, path: str) -> list[dict]:
    """The primitive parts of a ``compound``."""
    if isinstance(parts, (str, bytes, Mapping)) or not isinstance(parts, Sequence) or not parts:
        raise ctx.error(path, f"must be a non-empty list of parts, e.g. [{{kind: box, size: [0.1, 0.05, 0.02], pos: [0, 0, 0]}}], got {parts!r}")
    out = []
    for i, part in enumerate(parts):
        p = f"{path}[{i}]"
        kind = part.get("kind") if isinstance(part, Mapping) else None
        if not isinstance(kind, str) or kind not in PART_KINDS:
            raise ctx.error(f"{p}.kind", f"unknown part kind {kind!r}; valid part kinds: {', '.join(PART_KINDS)}")
        d = ctx.check_fields({k: v for k, v in part.items() if k != "kind"}, p, PART_KINDS[kind], PART_FIELDS_OPTIONAL)
        q: dict[str, Any] = {"kind": kind}
        for k in PART_KINDS[kind]:
            q[k] = ctx.vector(d[k], f"{p}.{k}", 3, positive=True) if k == "size" else ctx.number(d[k], f"{p}.{k}", positive=True)
        q["pos"] = ctx.vector(d["pos"], f"{p}.pos", 3)
        q["rpy_deg"] = ctx.vector(d["rpy_deg"], f"{p}.rpy_deg", 3)
        q["color"] = None if d["color"] is None else ctx.vector(d["color"], f"{p}.color", (3, 4))
        out.append(q)
    return out


def _parse_vhacd(ctx: _Ctx, v: Any, path: str) -> dict:
    from fgs_sim.decompose import VHACD_DEFAULTS, VHACD_RANGES

    d = ctx.check_fields(v, path, (), VHACD_DEFAULTS)
    out = {}
    for k, x in d.items():
        lo, hi, integer = VHACD_RANGES[k]
        x = ctx.number(x, f"{path}.{k}", lo=lo, hi=hi)
        out[k] = int(x) if integer else x
    return out


def is_container(shape: Mapping[str, Any]) -> bool:
    """Whether a validated shape has an interior (a built-in container, or a declared one)."""
    return shape["kind"] in CONTAINER_KINDS or bool(shape.get("interior"))


def _parse_shape(ctx: _Ctx, shape: Any, path: str, task_dir: str | None) -> dict:
    if not isinstance(shape, Mapping):
        raise ctx.error(path, f"must be a mapping with a 'kind', got {shape!r}")
    kind = shape.get("kind")
    if not isinstance(kind, str) or kind not in SHAPE_KINDS:
        raise ctx.error(f"{path}.kind", f"unknown shape kind {kind!r}; valid kinds: {', '.join(SHAPE_KINDS)}")
    required, optional = SHAPE_KINDS[kind]
    s = ctx.check_fields({k: v for k, v in shape.items() if k != "kind"}, path, required, optional)
    out: dict[str, Any] = {"kind": kind}
    for k, v in s.items():
        p = f"{path}.{k}"
        if v is None and k in required:
            raise ctx.error(p, "must be given, got null")
        if v is None:
            out[k] = None
        elif k in ("radius", "height", "length", "width", "diameter", "wall", "floor", "blade_length", "floor_diameter"):
            out[k] = ctx.number(v, p, positive=True)
        elif k in ("size", "radii"):
            out[k] = ctx.vector(v, p, 3, positive=True)
        elif k in ("squash",):
            out[k] = ctx.number(v, p, lo=0.3, hi=1.5)
        elif k in ("flat_bottom",):
            out[k] = ctx.number(v, p, lo=0.0, hi=0.8)
        elif k == "top_layer_height":
            out[k] = ctx.number(v, p, lo=0.0)
        elif k in ("top_layer_color", "blade_color"):
            out[k] = ctx.vector(v, p, (3, 4))
        elif k == "segments":
            out[k] = int(ctx.number(v, p, lo=6, hi=64))
        elif k == "scale":
            out[k] = ctx.number(v, p, positive=True) if not isinstance(v, Sequence) else ctx.vector(v, p, 3, positive=True)
        elif k == "collision":
            if v not in MESH_COLLISIONS:
                raise ctx.error(p, f"unknown mesh collision {v!r}; valid: {', '.join(MESH_COLLISIONS)}")
            out[k] = v
        elif k == "vhacd":
            out[k] = _parse_vhacd(ctx, v, p)
        elif k == "interior":
            out[k] = _parse_interior(ctx, v, p)
        elif k == "parts":
            out[k] = _parse_parts(ctx, v, p)
        elif k == "file":
            f = os.path.expanduser(str(v))
            if not os.path.isabs(f) and task_dir:
                f = os.path.join(task_dir, f)
            if not os.path.isfile(f):
                raise ctx.error(p, f"mesh file {v!r} not found (looked at {f!r})")
            out[k] = f
        else:  # pragma: no cover - every optional key is handled above
            out[k] = v
    if kind == "bowl":
        if out["wall"] * 2 >= out["diameter"] or out["wall"] >= out["height"]:
            raise ctx.error(f"{path}.wall", f"wall {out['wall']} m is too thick for diameter {out['diameter']} and height {out['height']}")
        if out["floor_diameter"] is not None and out["floor_diameter"] > out["diameter"]:
            raise ctx.error(f"{path}.floor_diameter", "must not exceed diameter")
    if kind == "open_box":
        sx, sy, sz = out["size"]
        if 2 * out["wall"] >= min(sx, sy) or out["floor"] >= sz:
            raise ctx.error(f"{path}.wall", f"walls ({out['wall']}) or floor ({out['floor']}) too thick for size {out['size']}")
    if kind == "knife" and out["blade_length"] >= out["length"]:
        raise ctx.error(f"{path}.blade_length", "must be shorter than the knife's length")
    if kind == "box" and out["top_layer_height"] >= out["size"][2]:
        raise ctx.error(f"{path}.top_layer_height", "must be less than size[2]")
    return out


def _warn_shared_names(task: str, source: str, objects: Sequence["ObjectSpec"]) -> None:
    """Warn when two of a task's objects answer to one name (a label or a synonym): the
    grounder may take one for the other, and a person reading the instruction too."""
    import warnings

    owner: dict[str, str] = {}
    for o in objects:
        for n in {str(o.label).lower(), *(str(x).lower() for x in (o.synonyms or ()))}:
            if n in owner and owner[n] != o.name:
                where = f"task {task!r}" + (f" ({source})" if source else "")
                warnings.warn(f"{where}: objects {owner[n]!r} and {o.name!r} both answer to {n!r}; "
                              "an instruction naming it may move either: rename a label or a synonym", UserWarning, stacklevel=3)
            owner.setdefault(n, o.name)


def _check_goal_fits_workspace(ctx, relation: str, params: Mapping[str, Any], placement: Mapping[str, Any], lower, upper) -> None:
    """Refuse a beside-the-reference goal whose nearest allowed spot, ``min_gap`` from the
    reference's centre (the most lenient reading: a reference of no size), leaves the workspace
    for every start of the reference: no trial could meet it. Directional kinds in the robot
    frame are checked along their direction, the bands in every direction."""
    gap = params.get("min_gap")
    if not isinstance(gap, float) or gap <= 0:
        return
    from fgs_core.relations import direction_of, relation_kind

    spec = relation_kind(relation)
    if spec.support is not None or not spec.needs_reference:
        return
    fwd, left = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    if spec.direction is not None:
        if str(params.get("frame", "robot")) not in ("robot", "base", "world"):
            return  # a camera's frame: the cameras are placed later
        dirs = [direction_of(spec.direction, fwd, left)]
    else:
        dirs = [np.array([np.cos(a), np.sin(a)]) for a in np.linspace(0, 2 * np.pi, 32, endpoint=False)]
    corners = [np.array([x, y]) for x in placement["x"] for y in placement["y"]]
    lo, hi = np.asarray(lower[:2], dtype=float), np.asarray(upper[:2], dtype=float)
    if not any(np.all((c + gap * u >= lo) & (c + gap * u <= hi)) for c in corners for u in dirs):
        raise ctx.error(
            "target.params.min_gap",
            f"{relation} with min_gap {gap} m leaves the workspace x {lo[0]}..{hi[0]}, y {lo[1]}..{hi[1]} wherever the reference "
            "starts; lower min_gap, move the reference's placement or widen the workspace",
        )


def parse_task(task: Mapping[str, Any], source: str | None = None, task_dir: str | None = None) -> TaskDef:
    """Validate a task dict (see the module docstring); every problem is one ``ConfigError``
    line naming the task, its file and the field (a value of a kind no check foresaw is still
    one line, naming the task and its file)."""
    try:
        return _parse_task(task, source, task_dir)
    except ConfigError:
        raise
    except (TypeError, ValueError, KeyError, AttributeError, IndexError, OverflowError) as exc:
        name = task.get("name", "?") if isinstance(task, Mapping) else "?"
        where = f"task {name!r}" + (f" ({source})" if source else "")
        from fgs_core.validation import printable

        raise ConfigError(printable(f"{where}: a field has a value of the wrong kind ({type(exc).__name__}: {exc}); "
                                    "check the file against docs/tasks.md")) from None


def _parse_task(task: Mapping[str, Any], source: str | None = None, task_dir: str | None = None,
                moved: frozenset[str] | None = None) -> TaskDef:
    """Validate a task dict and return a ``TaskDef``; raises ``ConfigError`` naming the field.
    The steps, in order: the top-level fields and the workspace, the objects, the active
    distractors, the target (object, relation and its parameters, region), the success
    tolerances, the instruction templates, the vocabulary."""
    task = _to_plain(task)
    name = str(task.get("name", "<unnamed>")) if isinstance(task, Mapping) else "<unnamed>"
    if source is None:
        source = task_file_for(name) or ""
    if task_dir is None and source:
        task_dir = os.path.dirname(source)
    ctx = _Ctx(name, source)
    if isinstance(task, Mapping) and task.get("goals") is not None:
        from fgs_sim.goals import parse_goals

        return parse_goals(task, source, task_dir, ctx, _parse_task)
    t = ctx.check_fields(task, "", TOP_FIELDS_REQUIRED, TOP_FIELDS_OPTIONAL)
    if not isinstance(t["name"], str) or not t["name"].strip():
        raise ctx.error("name", f"must be a non-empty string, got {t['name']!r}")
    keep_out = ctx.number(t["keep_out"], "keep_out", lo=0.0)
    tries = int(ctx.number(t["max_placement_tries"], "max_placement_tries", lo=1))
    ws = ctx.check_fields(t["workspace"], "workspace", ("lower", "upper"), {})
    lower = np.array(ctx.vector(ws["lower"], "workspace.lower", 3))
    upper = np.array(ctx.vector(ws["upper"], "workspace.upper", 3))
    if np.any(lower >= upper):
        raise ctx.error("workspace", f"lower {lower.tolist()} must be below upper {upper.tolist()} on every axis")

    objs_raw = t["objects"]
    if not isinstance(objs_raw, Mapping) or not objs_raw:
        raise ctx.error("objects", "must be a non-empty mapping of object name -> object fields")
    all_objects = [_parse_object(ctx, oname, o, lower, upper, task_dir) for oname, o in objs_raw.items()]
    active = _active_objects(ctx, t["distractors"], all_objects)
    _warn_shared_names(name, source, active)
    tg, rel_params, region = _parse_target(ctx, t["target"], all_objects, lower, upper, moved)
    success = _parse_success(ctx, t["success"])
    instructions = _parse_instructions(ctx, t["instructions"])
    vocabulary = _vocabulary(ctx, t["vocabulary"], all_objects)
    return TaskDef(
        name=t["name"],
        source=source,
        description=str(t["description"] or ""),
        objects=active,
        all_objects=tuple(all_objects),
        instructions=instructions,
        target_object=tg["object"],
        relation=tg["relation"],
        reference=tg["reference"],
        relation_params=rel_params,
        region=region,
        success=success,
        keep_out=keep_out,
        max_placement_tries=tries,
        workspace_lower=lower,
        workspace_upper=upper,
        vocabulary=vocabulary,
    )


def _parse_object(ctx: "_Ctx", oname: Any, o: Any, lower: np.ndarray, upper: np.ndarray, task_dir: str | None) -> ObjectSpec:
    """One entry of ``objects``: its role, shape, colour, start placement (inside the
    workspace), names and physical properties."""
    p = f"objects.{oname}"
    od = ctx.check_fields(o, p, OBJECT_FIELDS_REQUIRED, OBJECT_FIELDS_OPTIONAL)
    if od["role"] not in ROLES:
        raise ctx.error(f"{p}.role", f"unknown role {od['role']!r}; valid roles: {', '.join(ROLES)}")
    shape = _parse_shape(ctx, od["shape"], f"{p}.shape", task_dir)
    color = ctx.vector(od["color"], f"{p}.color", (3, 4))
    if any(c < 0 or c > 1 for c in color):
        raise ctx.error(f"{p}.color", f"components must be in [0, 1], got {color}")
    rgba = tuple(color) if len(color) == 4 else (*color, 1.0)
    if od["placement"] is None:
        raise ctx.error(f"{p}.placement", "missing (required): where the object starts, e.g. {x: [0.35, 0.65], y: [-0.25, 0.25]}")
    pl = ctx.check_fields(od["placement"], f"{p}.placement", ("x", "y"), {"yaw_deg": PLACEMENT_FIELDS["yaw_deg"]})
    placement = {
        "x": ctx.interval(pl["x"], f"{p}.placement.x"),
        "y": ctx.interval(pl["y"], f"{p}.placement.y"),
        "yaw_deg": ctx.interval(pl["yaw_deg"], f"{p}.placement.yaw_deg"),
    }
    for ax, i in (("x", 0), ("y", 1)):
        lo, hi = placement[ax]
        if lo < lower[i] or hi > upper[i]:
            raise ctx.error(f"{p}.placement.{ax}", f"range {placement[ax]} leaves the workspace [{lower[i]}, {upper[i]}]")
    syn = od["synonyms"] or []
    if isinstance(syn, str) or not isinstance(syn, Sequence):
        raise ctx.error(f"{p}.synonyms", f"must be a list of strings, got {syn!r}")
    label = str(od["label"] if od["label"] else oname)
    return ObjectSpec(
        name=str(oname),
        role=od["role"],
        shape=shape,
        label=label,
        synonyms=tuple(str(s) for s in syn),
        color=rgba,  # type: ignore[arg-type]
        mass=ctx.number(od["mass"], f"{p}.mass", positive=True),
        friction=ctx.number(od["friction"], f"{p}.friction", lo=0.0),
        rolling_friction=ctx.number(od["rolling_friction"], f"{p}.rolling_friction", lo=0.0),
        spinning_friction=ctx.number(od["spinning_friction"], f"{p}.spinning_friction", lo=0.0),
        restitution=ctx.number(od["restitution"], f"{p}.restitution", lo=0.0, hi=1.0),
        placement=placement,
    )


def _active_objects(ctx: "_Ctx", dsel: Any, all_objects: list[ObjectSpec]) -> tuple[ObjectSpec, ...]:
    """The objects in the scene: every non-distractor, and the distractors ``distractors``
    selects (true: all of role distractor, false/none: none, or a list of names)."""
    distractor_names = [o.name for o in all_objects if o.role == "distractor"]
    if dsel is None or dsel is False:
        active_d: list[str] = []
    elif dsel is True:
        active_d = distractor_names
    elif isinstance(dsel, Sequence) and not isinstance(dsel, str):
        active_d = []
        for i, dn in enumerate(dsel):
            if dn not in distractor_names:
                raise ctx.error(
                    f"distractors[{i}]",
                    f"{dn!r} is not an object with role 'distractor'; choose from: {', '.join(distractor_names) or '(none)'}",
                )
            active_d.append(str(dn))
    else:
        raise ctx.error("distractors", f"must be true, false or a list of distractor names, got {dsel!r}")
    return tuple(o for o in all_objects if o.role != "distractor" or o.name in active_d)


def _parse_target(ctx: "_Ctx", target: Any, all_objects: list[ObjectSpec], lower: np.ndarray, upper: np.ndarray,
                  moved: frozenset[str] | None = None) -> tuple[dict, dict, dict]:
    """``target``: the fields (object, reference, relation), the relation's resolved
    parameters (the goal must fit the workspace) and the region (``_parse_region``)."""
    names = [o.name for o in all_objects]
    tg = ctx.check_fields(target, "target", TARGET_FIELDS_REQUIRED, TARGET_FIELDS_OPTIONAL)
    for k in ("object", "reference"):
        if tg[k] not in names:
            raise ctx.error(f"target.{k}", f"{tg[k]!r} is not one of the task's objects: {', '.join(names)}")
    if tg["object"] == tg["reference"]:
        raise ctx.error("target.reference", "must differ from target.object")
    if tg["relation"] is True:
        raise ctx.error("target.relation", 'got the YAML boolean true: write relation: "on" in quotes')
    judged = judged_relations()
    if tg["relation"] not in judged:
        others = [k for k in relation_kinds() if k not in judged]
        raise ctx.error(
            "target.relation",
            f"unknown relation {tg['relation']!r}; a task's goal needs a registered relation with a success test: "
            f"{', '.join(judged)}" + (f" (registered without one: {', '.join(others)})" if others else ""),
        )
    if not isinstance(tg["params"] or {}, Mapping):
        raise ctx.error("target.params", f"must be a mapping of the relation's parameters, got {tg['params']!r}")
    try:
        rel_params = dict(resolve_params(Relation(tg["relation"], tg["object"], tg["reference"], dict(tg["params"] or {}))))
    except ConfigError as exc:
        raise ctx.error("target.params", str(exc)) from None
    by_name = {o.name: o for o in all_objects}
    _check_goal_fits_workspace(ctx, tg["relation"], rel_params, by_name[tg["reference"]].placement, lower, upper)
    if by_name[tg["object"]].role != "manipulated":
        raise ctx.error("target.object", f"{tg['object']!r} must have role 'manipulated'")
    moved = frozenset([tg["object"]]) if moved is None else moved  # a task with goals moves each goal's object
    others = [o.name for o in all_objects if o.role == "manipulated" and o.name not in moved]
    if others:  # an object "manipulated" that no goal moves would never be judged
        raise ctx.error("objects", f"{', '.join(repr(n) for n in others)} {'has' if len(others) == 1 else 'have'} role 'manipulated' but no "
                                   f"goal moves {'it' if len(others) == 1 else 'them'} (moved: {', '.join(sorted(moved))}): give "
                                   f"{'it' if len(others) == 1 else 'them'} role 'reference' or 'distractor', or a goal")
    if by_name[tg["reference"]].role == "distractor":
        raise ctx.error("target.reference", f"{tg['reference']!r} is a distractor; give it role 'reference'")
    return tg, rel_params, _parse_region(ctx, tg["region"], tg["relation"], tg["reference"], by_name[tg["reference"]].shape)


def _parse_region(ctx: "_Ctx", region: Any, relation: str, reference: str, ref_shape: dict) -> dict:
    """``target.region``: none (the reference's own interior or top; ``inside`` needs a
    container) or an explicit cylinder or box in the reference's frame."""
    region = ctx.check_fields(region or {}, "target.region", (), REGION_FIELDS)
    region["margin"] = ctx.number(region["margin"], "target.region.margin", lo=0.0)
    ref_kind = ref_shape["kind"]
    if region["kind"] is None:
        if not is_container(ref_shape) and relation == "inside":
            raise ctx.error(
                "target.region.kind",
                f"the reference {reference!r} is a {ref_kind!r}, not a container ({', '.join(CONTAINER_KINDS)}, "
                "or a mesh or compound with an interior); "
                "give an explicit region (kind: cylinder|box, center, radius|half_extents, z_range)",
            )
        return region
    if region["kind"] not in ("cylinder", "box"):
        raise ctx.error("target.region.kind", f"unknown region kind {region['kind']!r}; valid: cylinder, box")
    region["center"] = ctx.vector(region["center"], "target.region.center", 2)
    if region["kind"] == "cylinder":
        if region["radius"] is None:
            raise ctx.error("target.region.radius", "missing (required for a cylinder region)")
        region["radius"] = ctx.number(region["radius"], "target.region.radius", positive=True)
    else:
        if region["half_extents"] is None:
            raise ctx.error("target.region.half_extents", "missing (required for a box region)")
        region["half_extents"] = ctx.vector(region["half_extents"], "target.region.half_extents", 2, positive=True)
    if region["z_range"] is None:
        raise ctx.error("target.region.z_range", "missing (required for an explicit region): [z_min, z_max] in the reference's frame")
    region["z_range"] = ctx.interval(region["z_range"], "target.region.z_range")
    return region


def _parse_success(ctx: "_Ctx", success: Any) -> dict:
    """``success``: the tolerances of the success test (flags true/false, numbers >= 0)."""
    succ = ctx.check_fields(success or {}, "success", (), SUCCESS_FIELDS)
    for k, v in succ.items():
        if k in ("fully_inside", "exclusive"):
            if not isinstance(v, bool):
                raise ctx.error(f"success.{k}", f"must be true or false, got {v!r}")
        elif k == "max_tilt_deg" and v is None:
            pass
        else:
            succ[k] = ctx.number(v, f"success.{k}", lo=0.0)
    return succ


def _parse_instructions(ctx: "_Ctx", instr: Any) -> tuple[str, ...]:
    """``instructions``: one template or a list, each with only ``{object}`` and ``{target}``."""
    if isinstance(instr, str):
        instr = [instr]
    if not isinstance(instr, Sequence) or not instr:
        raise ctx.error("instructions", "must be a non-empty list of templates, e.g. 'put the {object} in the {target}'")
    for i, s in enumerate(instr):
        if not isinstance(s, str) or not s.strip():
            raise ctx.error(f"instructions[{i}]", f"must be a non-empty string, got {s!r}")
        try:
            s.format(object="x", target="y")
        except (KeyError, IndexError, ValueError) as exc:
            raise ctx.error(f"instructions[{i}]", f"bad template {s!r} ({exc!r}); use only the placeholders {{object}} and {{target}}") from None
    return tuple(instr)


def _vocabulary(ctx: "_Ctx", vocab_extra: Any, all_objects: list[ObjectSpec]) -> tuple[str, ...]:
    """The objects' labels, then ``vocabulary``'s extra labels, each once, in that order."""
    vocab_extra = vocab_extra or []
    if isinstance(vocab_extra, str) or not isinstance(vocab_extra, Sequence):
        raise ctx.error("vocabulary", f"must be a list of labels, got {vocab_extra!r}")
    vocab: list[str] = []
    for o in all_objects:
        if o.label not in vocab:
            vocab.append(o.label)
    for v in vocab_extra:
        if str(v) not in vocab:
            vocab.append(str(v))
    return tuple(vocab)


def load_task_file(path: str) -> TaskDef:
    """Read and validate one task YAML file (errors name the file)."""
    import yaml

    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except OSError as exc:
        raise ConfigError(f"task file {path!r}: cannot read it ({exc})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"task file {path!r}: not valid YAML ({exc})") from None
    if not isinstance(data, Mapping):
        raise ConfigError(f"task file {path!r}: must hold a mapping of task fields, got {type(data).__name__}")
    return parse_task(data, source=path, task_dir=os.path.dirname(os.path.abspath(path)))


def placed_footprint(poly: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """The x,y footprint polygon ``poly`` (object frame, (n,2)) turned by ``yaw`` (rad) and moved
    to (x, y) (m, world frame)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return poly @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def sample_layout(
    task: TaskDef,
    footprints: Mapping[str, np.ndarray],
    rng: np.random.Generator,
    accept: Callable[[dict[str, tuple[float, float, float]]], bool] | None = None,
    max_layouts: int = 50,
) -> dict[str, tuple[float, float, float]]:
    """Seeded initial (x, y, yaw radians) of every active object.

    ``footprints[name]`` is the object's convex footprint (M,2), counter-clockwise, in its own
    frame; placed footprints keep ``keep_out`` metres of free space between them. Objects are
    placed largest first, each in up to ``max_placement_tries`` tries. A layout in which an
    object finds no place, or which ``accept`` refuses (the goal has no room:
    ``fgs_sim.goal_room``), is drawn again from the same generator, up to ``max_layouts``
    layouts in all; then a ``ConfigError`` naming the object (or the goal). A seed whose first
    layout is complete and accepted keeps it: the retries only change seeds that had none.
    """
    unplaced: str | None = None
    for _ in range(max(1, int(max_layouts))):
        layout, unplaced_now = _draw_layout(task, footprints, rng)
        if layout is None:
            unplaced = unplaced_now
            continue
        if accept is None or accept(layout):
            return layout
    where = f"task {task.name!r}" + (f" ({task.source})" if task.source else "")
    if unplaced is not None:
        raise ConfigError(f"{where}: {unplaced} (in each of {max_layouts} layouts drawn); widen its x/y ranges, reduce keep_out or remove distractors")
    raise ConfigError(
        f"{where}: none of {max_layouts} layouts drawn leaves room to put {task.target_object!r} {task.relation.replace('_', ' ')} "
        f"{task.reference!r} (other objects or the workspace's edge take the whole goal); widen the placements, "
        "remove distractors or loosen the goal's gaps"
    )


def _draw_layout(
    task: TaskDef, footprints: Mapping[str, np.ndarray], rng: np.random.Generator
) -> tuple[dict[str, tuple[float, float, float]] | None, str | None]:
    """One draw of every object in turn: (the layout, None), or (None, what could not be placed)."""
    placed: dict[str, tuple[float, float, float]] = {}
    polys: dict[str, np.ndarray] = {}
    radius = {n: float(np.hypot(*np.asarray(fp).T).max()) for n, fp in footprints.items()}
    order = sorted(task.objects, key=lambda o: -radius[o.name])
    for o in order:
        pl = o.placement
        fp = np.asarray(footprints[o.name], dtype=float)
        for _ in range(task.max_placement_tries):
            x = float(rng.uniform(*pl["x"]))
            y = float(rng.uniform(*pl["y"]))
            yaw = math.radians(float(rng.uniform(*pl["yaw_deg"])))
            poly = placed_footprint(fp, x, y, yaw)
            ok = True
            for n, (px, py, _) in placed.items():
                if math.hypot(x - px, y - py) >= radius[o.name] + radius[n] + task.keep_out:
                    continue  # bounding circles already far enough apart
                if float(footprint_clearance(poly, polys[n])[0]) < task.keep_out:
                    ok = False
                    break
            if ok:
                placed[o.name] = (x, y, yaw)
                polys[o.name] = poly
                break
        else:
            return None, (f"field 'objects.{o.name}.placement': cannot place {o.name!r} with keep_out {task.keep_out} m "
                          f"away from {', '.join(placed) or 'nothing'} after {task.max_placement_tries} tries")
    return {o.name: placed[o.name] for o in task.objects}, None


def resolve_object(task: TaskDef, token: str) -> str:
    """An active object's name from its name or its role (the first active object of that role);
    raises ConfigError listing the choices."""
    names = [o.name for o in task.objects]
    if token in names:
        return token
    for o in task.objects:
        if o.role == token:
            return o.name
    raise ConfigError(
        f"task {task.name!r}: no active object named or with the role {token!r}; "
        f"objects: {', '.join(names)}; roles: {', '.join(sorted({o.role for o in task.objects}))}"
    )


def place_in_contact(
    task: TaskDef,
    footprints: Mapping[str, np.ndarray],
    layout: Mapping[str, tuple[float, float, float]],
    pairs: Sequence[Sequence[str]],
    gap: float = 0.002,
    clearance: float = 0.005,
) -> tuple[dict[str, tuple[float, float, float]], list[dict]]:
    """Slide the second object of each pair straight towards the first until their footprints
    are within ``gap`` metres (objects that touch: the hard case for segmentation).

    Returns the new layout and one record per pair (``touching`` False when the slide would
    come within ``clearance`` of a third object; that object then stays where it was). Pure
    geometry on the footprints of ``sample_layout``; deterministic.
    """
    out = dict(layout)
    records = []
    for pair in pairs:
        if len(pair) != 2:
            raise ConfigError(f"env.touching_pairs: each pair names two objects, got {list(pair)}")
        a, b = (resolve_object(task, str(t)) for t in pair)
        if a == b:
            raise ConfigError(f"env.touching_pairs: {list(pair)} names {a!r} twice")
        ax, ay, ayaw = out[a]
        bx, by, byaw = out[b]
        pa = placed_footprint(np.asarray(footprints[a], float), ax, ay, ayaw)
        fb = np.asarray(footprints[b], float)

        def at(s: float, ax: float = ax, ay: float = ay, bx: float = bx, by: float = by) -> tuple[float, float]:
            return bx + s * (ax - bx), by + s * (ay - by)

        lo, hi = 0.0, 1.0  # distance(lo) > gap, distance(hi) == 0 (b's centre on a's)
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if float(footprint_clearance(placed_footprint(fb, *at(mid), byaw), pa)[0]) > gap:
                lo = mid
            else:
                hi = mid
        x, y = at(lo)
        poly = placed_footprint(fb, x, y, byaw)
        clear = all(float(footprint_clearance(poly, placed_footprint(np.asarray(footprints[n], float), *out[n]))[0]) >= clearance for n in out if n not in (a, b))
        if clear:
            out[b] = (x, y, byaw)
        records.append({"pair": [a, b], "touching": bool(clear), "gap_m": float(footprint_clearance(poly, pa)[0]) if clear else None})
    return out, records
