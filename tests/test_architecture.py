"""The house rules, checked on the source: no import cycle, no arrow up the layers, rooms of a readable size.

Every ``import`` statement counts — at module level, inside functions, under
``TYPE_CHECKING`` — because a lazy import is still a dependency: it only moves the failure
to run time. docs/architecture.md describes the layers.
"""

from __future__ import annotations

import ast
import pathlib
import re
from collections.abc import Iterator

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]

#: Source trees and the dotted name they install as.
ROOTS = {REPO / "erik": "erik", REPO / "cli": "erik.cli", REPO / "plugin" / "erik_blender": "erik_blender"}

#: Layers, lowest first: a module may import from its own layer or a lower one. The first
#: matching prefix decides (longest prefixes are listed before their parents).
LAYERS: list[tuple[int, tuple[str, ...]]] = [
    (0, ("erik.errors", "erik._jit", "erik._clock", "erik._atomic", "erik._types", "erik._version", "erik.rotations")),
    (
        1,
        (
            "erik.skeleton",
            "erik.presets",
            "erik.hyperparameters",
            "erik.result",
            "erik.kinematics",
            "erik.error_function",
            "erik.joint_model",
            "erik.inputs",
            "erik.interface",
            "erik.random_rig",
            "erik.rig_model",
            "erik.rig_draft",
            "erik.samples",
        ),
    ),
    (2, ("erik._erik", "erik.solver", "erik.classic", "erik.motion_filter", "erik.sequence", "erik.look_at")),
    (3, ("erik.registry",)),
    (4, ("erik.io",)),
    (5, ("erik.robot",)),
    (6, ("erik.evaluation", "erik.jobs")),
    (7, ("erik.cli", "erik_blender")),
]
LAYER_NAMES = {0: "base", 1: "model", 2: "solvers", 3: "registry", 4: "io", 5: "robot", 6: "apps", 7: "top"}
TOP = 7  # the ``erik`` package itself (erik/__init__.py) re-exports everything: it is at the top

MAX_LINES = 450


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for root, dotted in ROOTS.items():
        for f in sorted(root.rglob("*.py")):
            parts = list(f.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([dotted, *parts])] = f
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _imports(name: str, path: pathlib.Path) -> Iterator[tuple[str, int]]:
    """(imported module, line) for every import statement of one module, resolved to our modules."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = name if _is_package(name) else name.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield from _resolve(alias.name, (), node.lineno)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            yield from _resolve(base, tuple(a.name for a in node.names), node.lineno)


def _resolve(base: str, names: tuple[str, ...], line: int) -> Iterator[tuple[str, int]]:
    submodules = [f"{base}.{n}" for n in names if f"{base}.{n}" in MODULES]
    yield from ((m, line) for m in submodules)
    if len(submodules) < len(names) or not names:
        # names that are not submodules come from the module itself (or its package __init__)
        probe = base
        while probe and probe not in MODULES:
            probe = probe.rpartition(".")[0]
        if probe:
            yield probe, line


def _graph() -> dict[str, dict[str, int]]:
    """module → {imported module: first line}; importing a.b.c also imports the packages a.b and a
    (their ``__init__`` runs first), so those count too — except the importer's own packages."""
    edges: dict[str, dict[str, int]] = {m: {} for m in MODULES}
    for name, path in MODULES.items():
        own = {name.rsplit(".", k)[0] for k in range(1, name.count(".") + 1)} | {name}
        for target, line in _imports(name, path):
            parts = target.split(".")
            for k in range(1, len(parts) + 1):
                dep = ".".join(parts[:k])
                if dep in MODULES and dep not in own and (dep == target or _is_package(dep)):
                    edges[name].setdefault(dep, line)
    return edges


GRAPH = _graph()


def layer_of(module: str) -> int:
    if module == "erik":
        return TOP
    for layer, prefixes in LAYERS:
        if any(module == p or module.startswith(p + ".") or module.startswith(p + "_") for p in prefixes):
            return layer
    raise AssertionError(f"module {module} has no layer: add it to LAYERS in tests/test_architecture.py")


def _cycles(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for start in edges:
        if start in index:
            continue
        work = [(start, iter(edges[start]))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, it = work[-1]
            nxt = next(it, None)
            if nxt is not None:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(edges[nxt])))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    m = stack.pop()
                    on_stack.discard(m)
                    comp.append(m)
                    if m == node:
                        break
                if len(comp) > 1:
                    found.append(sorted(comp))
    return found


def test_the_checker_sees_real_imports():
    # the graph must know erik's own structure, or the tests below prove nothing
    assert "erik.solver" in GRAPH["erik"]
    assert "erik.errors" in GRAPH["erik.solver"]
    assert any(t.startswith("erik.motion_filter") for t in GRAPH["erik.robot.bridge"]) or any(
        t.startswith("erik.motion_filter") for m, e in GRAPH.items() if m.startswith("erik.robot") for t in e
    )
    assert len(MODULES) > 40


def test_cycle_detector_finds_a_cycle():
    assert _cycles({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b": 1}, "b": {}}) == []


def test_no_import_cycle():
    cycles = _cycles(GRAPH)
    described = [
        " → ".join(c) + "  (" + ", ".join(f"{a}:{GRAPH[a][b]}→{b}" for a in c for b in c if b in GRAPH[a]) + ")"
        for c in cycles
    ]
    assert cycles == [], "import cycles:\n" + "\n".join(described)


def test_no_arrow_up_the_layers():
    up = []
    for src, targets in GRAPH.items():
        for dst, line in targets.items():
            if layer_of(dst) > layer_of(src):
                up.append(
                    f"{MODULES[src].relative_to(REPO)}:{line}: {src} ({LAYER_NAMES[layer_of(src)]}) imports "
                    f"{dst} ({LAYER_NAMES[layer_of(dst)]})"
                )
    assert up == [], "imports up the layers:\n" + "\n".join(up)


def test_registry_targets_sit_below_the_registry():
    # the registry imports its solvers by name (importlib), which the import graph cannot see
    import erik.registry

    for name, entry in erik.registry._REGISTRY.items():
        if isinstance(entry.target, str):
            module = entry.target.partition(":")[0]
            assert module in MODULES, f"{name}: {module} is not a module of erik"
            assert layer_of(module) <= layer_of("erik.registry"), f"{name}: {module} sits above the registry"
            assert entry.factory() is not None


def test_every_module_has_a_layer():
    for m in MODULES:
        layer_of(m)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_size(module):
    n = len(MODULES[module].read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{MODULES[module].relative_to(REPO)} has {n} lines (at most {MAX_LINES}): split it"


def test_no_reference_outside_the_repository():
    bad = []
    for f in [*MODULES.values(), *(REPO / "docs").glob("*.md"), REPO / "README.md"]:
        text = f.read_text(encoding="utf-8")
        for needle in ("ERIK-NOTES", "../shared", "shared/docs", "shared/seeds"):
            if needle in text:
                bad.append(f"{f.relative_to(REPO)}: {needle}")
    assert bad == []


def test_every_package_is_installed():
    import tomllib

    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["packages"])
    found = {m for m in MODULES if _is_package(m) and not m.startswith("erik_blender")} | {"erik.cli"}
    assert listed == found, f"pyproject.toml [tool.setuptools] packages: add {found - listed}, drop {listed - found}"


def test_the_readme_layout_names_every_module():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = text[text.index("## Layout") :]
    block = block[block.index("```text") : block.index("```", block.index("```text") + 7)]
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", block))
    missing = sorted(
        MODULES[m].relative_to(REPO).as_posix()
        for m in MODULES
        if m.startswith("erik.") and not m.startswith("erik.cli") and MODULES[m].stem not in words | {"__init__"}
    )
    assert missing == [], f"README.md's layout section does not name: {missing}"
