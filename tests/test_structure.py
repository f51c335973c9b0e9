"""The package's import structure: no import cycle between oswec_ros modules, and ROS 2 only in nodes/.

Every ``import`` statement of the package is read with ast, at module level and inside
functions alike (a lazy import is still a dependency), relative imports resolved against
the importing module.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "oswec_ros"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE
ROS_EDGE = f"{PACKAGE}.nodes"  # the only package that may import ROS 2
# top-level names of ROS 2 Python packages: the client library, its interfaces and messages
ROS_PACKAGES = ("rclpy", "rcl_interfaces", "rosgraph_msgs", "std_msgs", "sensor_msgs", "builtin_interfaces",
                "oswec_interfaces")
ROS_PREFIXES = ("rosidl",)  # rosidl_runtime_py, rosidl_adapter, rosidl_parser, ...


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(source: str, module: str, is_package: bool) -> list[tuple[int, str, tuple[str, ...]]]:
    """(line, absolute module name, names imported from it) of every import statement in ``source``
    (names empty for ``import X``)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name, ()) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = module.split(".")
                keep = len(parts) - node.level + (1 if is_package else 0)
                base = ".".join(parts[:keep] + ([node.module] if node.module else []))
            else:
                base = node.module
            found.append((node.lineno, base, tuple(alias.name for alias in node.names)))
    return found


def package_imports(root: Path = ROOT) -> dict[str, list[tuple[int, str]]]:
    """module -> its imports, for every module of the package under ``root``."""
    return {module_name(p, root): imports_of(p.read_text(), module_name(p, root), p.name == "__init__.py")
            for p in sorted(root.rglob("*.py"))}


def is_ros(name: str) -> bool:
    top = name.split(".")[0]
    return top in ROS_PACKAGES or top.startswith(ROS_PREFIXES)


def ros_violations(imports: dict) -> list[str]:
    """One line per import statement of a ROS 2 package outside :data:`ROS_EDGE`."""
    first = {}
    for module, found in imports.items():
        if module == ROS_EDGE or module.startswith(ROS_EDGE + "."):
            continue
        for line, name, _ in found:
            if is_ros(name):
                first.setdefault((module, line), name)
    return [f"{module} line {line}: imports {name} (ROS 2 belongs in {ROS_EDGE})"
            for (module, line), name in first.items()]


def dependency_graph(imports: dict) -> dict[str, set[str]]:
    """module -> the package's modules it imports. ``from P import m`` of a submodule m is an edge
    to P.m; of anything else, to P (a package's ``__init__`` counts as a module)."""
    modules = set(imports)
    graph = {}
    for module, found in imports.items():
        targets = set()
        for _, base, names in found:
            submodules = {f"{base}.{n}" for n in names} & modules
            targets |= submodules
            if len(submodules) < len(names) or not names:
                targets.add(base)
        graph[module] = (targets & modules) - {module}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component with more than one module (Tarjan), as a sorted list;
    each is reported with one cycle through it."""
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(component)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(_one_cycle(graph, c) for c in components)


def _one_cycle(graph: dict[str, set[str]], component: set[str]) -> list[str]:
    """A shortest cycle through the first module of ``component``: [a, b, ..., a]."""
    start = min(component)
    paths, seen = [[start]], {start}
    while paths:
        path = paths.pop(0)
        for w in sorted(graph[path[-1]] & component):
            if w == start:
                return path + [start]
            if w not in seen:
                seen.add(w)
                paths.append(path + [w])
    raise AssertionError(f"no cycle in {component}")


def cycle_text(found: list[list[str]]) -> str:
    return "\n".join(" -> ".join(c) for c in found)


def test_no_ros_import_outside_nodes():
    violations = ros_violations(package_imports())
    assert not violations, "ROS 2 imports outside oswec_ros/nodes/:\n" + "\n".join(violations)


def test_no_import_cycle():
    found = cycles(dependency_graph(package_imports()))
    assert not found, "import cycles between oswec_ros modules:\n" + cycle_text(found)


# (importer package, imported package): record/ is pure MCAP, and only the CLI uses the CLI
FORBIDDEN = [(f"{PACKAGE}.record", ROS_EDGE), *((m, f"{PACKAGE}.commands") for m in
             (f"{PACKAGE}.{p.stem}" for p in ROOT.iterdir() if p.stem not in ("commands", "cli", "__init__")
              and (p.suffix == ".py" or p.is_dir())))]


def _inside(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def layer_violations(imports: dict) -> list[str]:
    graph = dependency_graph(imports)
    return [f"{m} imports {t}" for m, targets in graph.items() for t in sorted(targets)
            for importer, imported in FORBIDDEN if _inside(m, importer) and _inside(t, imported)]


def test_record_is_free_of_nodes_and_the_core_of_commands():
    violations = layer_violations(package_imports())
    assert not violations, "imports across layers:\n" + "\n".join(violations)


def test_the_walk_sees_every_module_and_lazy_imports():
    imports = package_imports()
    assert {"oswec_ros.cli", "oswec_ros.nodes.base", "oswec_ros.record"} <= set(imports)
    names = {name for _, name, _ in imports["oswec_ros.commands.replay"]}
    assert "oswec_ros.nodes.replay" in names  # imported inside a function, relative


@pytest.fixture
def planted(tmp_path):
    """A copy of a small package with a planted cycle and a planted ROS import."""
    pkg = tmp_path / PACKAGE
    (pkg / "nodes").mkdir(parents=True)
    (pkg / "sub").mkdir()
    (pkg / "record").mkdir()
    files = {
        "__init__.py": "",
        "a.py": "from . import b\n",
        "b.py": "def f():\n    from .sub import c\n",
        "sub/__init__.py": "",
        "sub/c.py": "from ..a import x\n",
        "record/__init__.py": "def h():\n    from ..nodes.n import k\n",
        "d.py": "def g():\n    from rclpy.node import Node\n",
        "e.py": "import rosidl_runtime_py\n",
        "nodes/__init__.py": "",
        "nodes/n.py": "import rclpy\nfrom std_msgs.msg import String\n",
    }
    for name, text in files.items():
        (pkg / name).write_text(text)
    return pkg


def test_planted_violations_are_caught(planted):
    imports = package_imports(planted)
    assert cycles(dependency_graph(imports)) == [["oswec_ros.a", "oswec_ros.b", "oswec_ros.sub.c", "oswec_ros.a"]]
    violations = ros_violations(imports)
    assert len(violations) == 2
    assert violations[0].startswith("oswec_ros.d line 2: imports rclpy.node")
    assert violations[1].startswith("oswec_ros.e line 1: imports rosidl_runtime_py")
    assert [v for v in layer_violations(imports) if "record" in v] == ["oswec_ros.record imports oswec_ros.nodes.n"]
