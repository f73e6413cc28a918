"""The import graph of the tree.

- The core imports no plugin, and no plugin imports another plugin's modules (what they share
  is a core contract, passed in or looked up through the plugin system).
- The core is three layers (docs/architecture.md): the contract (the modules at
  ``fgs_core/``'s own level), the geometry library (``fgs_core/geometry/``) and the
  application (``fgs_core/app/``). The contract imports neither subpackage, geometry imports
  the contract only, and ``fgs_core.testing`` (helpers for plugin authors' tests) imports the
  contract and geometry. The contract imports with numpy and pluggy alone; geometry needs
  numpy and scipy (the collision extra, python-fcl and trimesh, only inside
  ``fgs_core.geometry.collision``'s functions).
- No import cycle among the core's modules, counting the imports inside functions: none is
  deferred to break a cycle.

Every import counts, at module level or inside a function; the layer rules count those under
``if TYPE_CHECKING:`` too (the contract does not even name the layers above it), the cycle
check does not (they never run)."""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
CORE = ROOT / "fgs_core"
PLUGINS = sorted(p.name for p in (ROOT / "plugins").iterdir() if (p / "__init__.py").exists())

# which layers each layer may import
ALLOWED = {
    "contract": {"contract"},
    "geometry": {"contract", "geometry"},
    "testing": {"contract", "geometry", "testing"},
    "app": {"contract", "geometry", "app"},
}
CONTRACT_THIRD_PARTY = {"numpy", "pluggy"}
GEOMETRY_THIRD_PARTY = {"numpy", "scipy"}
GEOMETRY_DEFERRED_EXTRAS = {"fcl", "trimesh"}  # the collision extra, imported where a collision object is first built


def _imports(path: pathlib.Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name.split(".")[0]) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module.split(".")[0]))
    return out


def _violations(package_dir: pathlib.Path, allowed: set[str]) -> list[str]:
    bad = []
    for path in sorted(package_dir.rglob("*.py")):
        for line, top in _imports(path):
            if top in PLUGINS and top not in allowed:
                shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
                bad.append(f"{shown}:{line} imports {top}")
    return bad


def _module_name(path: pathlib.Path, root: pathlib.Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _core_imports(root: pathlib.Path, package: str = "fgs_core") -> dict[str, list[tuple[int, str, str]]]:
    """Each module of ``package`` under ``root`` -> its imports of the package's modules, as
    (line, module, where): every ``import`` statement, ``where`` being ``"module"``,
    ``"function"`` (deferred) or ``"typing"`` (under ``if TYPE_CHECKING:``). ``from P import
    name`` counts as an import of ``P.name`` when that is a module, else of ``P``."""
    modules = {_module_name(p, root): p for p in (root / package).rglob("*.py")}
    out: dict[str, list[tuple[int, str, str]]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        found: list[tuple[int, str, str]] = []

        def visit(node: ast.AST, where: str, name: str = name, path: pathlib.Path = path, found: list = found) -> None:
            for child in ast.iter_child_nodes(node):
                inner = where
                if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                    inner = "typing"
                elif where == "module" and isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                    inner = "function"
                targets: list[str] = []
                if isinstance(child, ast.Import):
                    targets = [a.name for a in child.names]
                elif isinstance(child, ast.ImportFrom):
                    if child.level:
                        base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                        base = base[: len(base) - (child.level - 1)]
                        mod = ".".join(base + ([child.module] if child.module else []))
                    else:
                        mod = child.module or ""
                    subs = [f"{mod}.{a.name}" for a in child.names if f"{mod}.{a.name}" in modules]
                    targets = subs or [mod]
                for t in targets:
                    while t and t not in modules and "." in t:
                        t = t.rsplit(".", 1)[0]
                    if t in modules and t != name:
                        found.append((child.lineno, t, where))
                visit(child, inner)

        visit(tree, "module")
        out[name] = found
    return out


def _layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) > 1 and parts[1] in ("geometry", "app", "testing"):
        return parts[1]
    return "contract"


def _layer_violations(root: pathlib.Path) -> list[str]:
    bad = []
    for module, imports in sorted(_core_imports(root).items()):
        for line, target, _ in imports:
            if _layer(target) not in ALLOWED[_layer(module)]:
                bad.append(f"{module}:{line} ({_layer(module)}) imports {target} ({_layer(target)})")
    return bad


def _cycles(root: pathlib.Path) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), and modules that
    import themselves."""
    graph = {m: sorted({t for _, t, where in imps if where != "typing"}) for m, imps in _core_imports(root).items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, []):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10000))
    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def test_there_are_plugins_to_check():
    assert {"fgs_sim", "fgs_scorers", "fgs_samplers", "fgs_gaussian", "fgs_lerobot"} <= set(PLUGINS)


def test_the_core_imports_no_plugin():
    assert _violations(ROOT / "fgs_core", allowed=set()) == []


def test_no_plugin_imports_another_plugin():
    bad = []
    for name in PLUGINS:
        bad += _violations(ROOT / "plugins" / name, allowed={name})
    assert bad == []


def test_the_check_would_see_a_violation(tmp_path):
    (tmp_path / "mod.py").write_text("def f():\n    from fgs_scorers.composite import CompositeScorer\n")
    assert _violations(tmp_path, allowed=set()) != []


def test_the_three_layers():
    assert {_layer(m) for m in _core_imports(ROOT)} == {"contract", "geometry", "app", "testing"}
    assert _layer_violations(ROOT) == []


def test_no_import_cycle_in_the_core():
    assert _cycles(ROOT) == []


def _fake_core(tmp_path: pathlib.Path, files: dict[str, str]) -> pathlib.Path:
    for rel, text in files.items():
        p = tmp_path / "fgs_core" / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return tmp_path


def test_the_layer_and_cycle_checks_would_see_a_violation(tmp_path):
    root = _fake_core(tmp_path, {
        "__init__.py": "",
        "types.py": "def f():\n    from fgs_core.app.pipeline import run\n",  # a deferred upward import
        "geometry/__init__.py": "",
        "geometry/shapes.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from fgs_core.app import cli\n",
        "app/__init__.py": "",
        "app/pipeline.py": "from fgs_core import types\n",
        "app/cli.py": "",
    })
    bad = _layer_violations(root)
    assert any(b.startswith("fgs_core.types:2 (contract) imports fgs_core.app.pipeline") for b in bad), bad
    assert any(b.startswith("fgs_core.geometry.shapes:3 (geometry) imports fgs_core.app.cli") for b in bad), bad
    assert _cycles(root) == [["fgs_core.app.pipeline", "fgs_core.types"]]


def _third_party(path: pathlib.Path, deferred: bool) -> set[str]:
    """The top-level names of what ``path`` imports from outside the standard library and the
    project, at module level (``deferred=False``) or anywhere (``deferred=True``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    nodes = ast.walk(tree) if deferred else [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    names = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in ("fgs_core", "__future__")}


def test_the_geometry_library_needs_numpy_and_scipy_only():
    bad = {}
    for path in sorted((CORE / "geometry").rglob("*.py")):
        extra = _third_party(path, deferred=True) - GEOMETRY_THIRD_PARTY
        if path.name == "collision.py":
            extra -= GEOMETRY_DEFERRED_EXTRAS
            assert not _third_party(path, deferred=False) & GEOMETRY_DEFERRED_EXTRAS
        if extra:
            bad[str(path.relative_to(ROOT))] = sorted(extra)
    assert bad == {}


def test_the_contract_imports_with_numpy_and_pluggy_alone():
    """Import every contract module in a process where any other third-party library
    (scipy, hydra, omegaconf, PIL...) refuses to import."""
    contract = sorted(m for m in _core_imports(ROOT) if _layer(m) == "contract")
    code = (
        "import sys\n"
        f"allowed = {sorted(CONTRACT_THIRD_PARTY)!r}\n"
        "class Refuse:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        top = name.split('.')[0]\n"
        "        if top in sys.stdlib_module_names or top in allowed or top.startswith(('fgs_core', '_')):\n"
        "            return None\n"
        "        raise ImportError(f'the contract imported {name}')\n"
        "sys.meta_path.insert(0, Refuse())\n"
        f"for m in {contract!r}:\n"
        "    __import__(m)\n"
        "print('ok', len(sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0 and out.stdout.startswith("ok"), out.stderr[-2000:]
