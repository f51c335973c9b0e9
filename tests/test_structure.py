"""The package's structure: no import cycle between oswec_ros modules, ROS 2 only in nodes/ (and the
ROS 2 launch files), rich only in commands/, a configuration that depends on nothing of the package,
short modules, and an ``oswec --help`` that loads no heavy library.

Every ``import`` statement of the package is read with ast, at module level and inside
functions alike (a lazy import is still a dependency), relative imports resolved against
the importing module. Each rule is a function, also run on a planted violation.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

PACKAGE = "oswec_ros"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE
PYPROJECT = ROOT.parent / "pyproject.toml"
# the only packages that may import ROS 2: the nodes and the `ros2 launch` files
ROS_EDGES = (f"{PACKAGE}.nodes", f"{PACKAGE}.launch")
# top-level names of the ROS 2 packages the project uses: the client library, its interfaces and
# messages, the launch system, the ament index, and (pyproject's build requirements) the build tools
ROS_PACKAGES = ("rclpy", "rcl_interfaces", "rosgraph_msgs", "std_msgs", "sensor_msgs", "builtin_interfaces",
                "diagnostic_msgs", "geometry_msgs", "tf2_msgs", "visualization_msgs", "oswec_interfaces",
                "launch", "launch_ros", "ament_index_python", "ament_package", "python_cmake_module")
ROS_PREFIXES = ("rosidl", "ament_cmake")  # rosidl_runtime_py, rosidl_adapter, ...; ament_cmake_pytest, ...
# ROS 2 packages any module may use, and why: a lookup of files in the ament index (record/ reads the
# message definitions there), no ROS 2 runtime
ROS_ANYWHERE = ("ament_index_python",)
RICH_EDGE = f"{PACKAGE}.commands"  # the only package that may import rich: the terminal is the CLI's
MAX_LINES = 450  # [lines] of any module
LINE_LIMITS = {f"{PACKAGE}.nodes.flap_dynamics": 150}  # [lines] of a thin node: its helpers in nodes/flap_io.py
CONFIG = f"{PACKAGE}.config"
CONFIG_MAY_IMPORT = ("pydantic", "yaml")  # besides the standard library
# what `oswec --help` must not load: the physics' and the twin's libraries, seconds of imports
HEAVY = ("numba", "scipy", "pandas", "xarray", "capytaine", "rclpy", "matplotlib")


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
    """One line per import statement of a ROS 2 package outside :data:`ROS_EDGES`."""
    first = {}
    for module, found in imports.items():
        if any(_inside(module, edge) for edge in ROS_EDGES):
            continue
        for line, name, _ in found:
            if is_ros(name) and name.split(".")[0] not in ROS_ANYWHERE:
                first.setdefault((module, line), name)
    return [f"{module} line {line}: imports {name} (ROS 2 belongs in {' or '.join(ROS_EDGES)})"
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
FORBIDDEN = [(f"{PACKAGE}.record", ROS_EDGES[0]), *((m, f"{PACKAGE}.commands") for m in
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


# ------------------------------------------------------------------ module length
def long_modules(root: Path = ROOT) -> list[str]:
    """One line per module over its limit (:data:`LINE_LIMITS`, else :data:`MAX_LINES`)."""
    found = []
    for path in sorted(root.rglob("*.py")):
        module, lines = module_name(path, root), len(path.read_text().splitlines())
        limit = LINE_LIMITS.get(module, MAX_LINES)
        if lines > limit:
            found.append(f"{module}: {lines} lines (at most {limit})")
    return found


def test_no_module_is_long():
    found = long_modules()
    assert not found, "modules to split by concern:\n" + "\n".join(found)


def test_a_long_module_is_caught(tmp_path):
    pkg = tmp_path / PACKAGE
    (pkg / "nodes").mkdir(parents=True)
    (pkg / "short.py").write_text("x = 1\n" * MAX_LINES)
    (pkg / "long.py").write_text("x = 1\n" * (MAX_LINES + 1))
    (pkg / "nodes" / "flap_dynamics.py").write_text("x = 1\n" * 151)
    assert long_modules(pkg) == ["oswec_ros.long: 451 lines (at most 450)",
                                 "oswec_ros.nodes.flap_dynamics: 151 lines (at most 150)"]


# ------------------------------------------------------------------ rich and the configuration
def rich_violations(imports: dict) -> list[str]:
    """One line per import of rich outside :data:`RICH_EDGE`."""
    return [f"{module} line {line}: imports {name} (printing belongs in {RICH_EDGE})"
            for module, found in imports.items() if not _inside(module, RICH_EDGE)
            for line, name, _ in found if name.split(".")[0] == "rich"]


def config_violations(source: str, module: str = CONFIG) -> list[str]:
    """One line per import of ``source`` (the configuration's module) of anything but the standard
    library and :data:`CONFIG_MAY_IMPORT`: the package's modules all read it, it reads none."""
    allowed = set(sys.stdlib_module_names) | set(CONFIG_MAY_IMPORT)
    return [f"{module} line {line}: imports {name}" for line, name, _ in imports_of(source, module, False)
            if name.split(".")[0] not in allowed]


def test_rich_only_in_commands():
    violations = rich_violations(package_imports())
    assert not violations, "rich outside oswec_ros/commands/:\n" + "\n".join(violations)


def test_config_imports_nothing_of_the_package():
    violations = config_violations((ROOT / "config.py").read_text())
    assert not violations, "oswec_ros/config.py must import only the standard library, pydantic, yaml:\n" + \
        "\n".join(violations)


def test_planted_rich_and_config_imports_are_caught(tmp_path):
    pkg = tmp_path / PACKAGE
    (pkg / "commands").mkdir(parents=True)
    (pkg / "report.py").write_text("def show():\n    from rich.table import Table\n")
    (pkg / "commands" / "show.py").write_text("import rich\n")
    assert rich_violations(package_imports(pkg)) == [
        "oswec_ros.report line 2: imports rich.table (printing belongs in oswec_ros.commands)"]
    source = "import re\nimport yaml\nfrom pydantic import BaseModel\nfrom .waves import x\nimport numpy\n"
    assert config_violations(source) == ["oswec_ros.config line 4: imports oswec_ros.waves",
                                         "oswec_ros.config line 5: imports numpy"]


# ------------------------------------------------------------------ oswec --help
def heavy_modules_after(code: str) -> list[str]:
    """The :data:`HEAVY` libraries loaded once ``code`` has run in a fresh interpreter."""
    report = f"import json, sys; print(json.dumps([m for m in {list(HEAVY)!r} if m in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", f"{code}\n{report}"], capture_output=True, text=True,
                         timeout=120, check=True)
    return json.loads(out.stdout.splitlines()[-1])


HELP = ("import oswec_ros.cli\nfrom typer.testing import CliRunner\n"
        "assert CliRunner().invoke(oswec_ros.cli.app, ['--help']).exit_code == 0")


def test_help_loads_no_heavy_library():
    assert heavy_modules_after(HELP) == []


def test_a_heavy_import_is_caught():
    assert heavy_modules_after(HELP + "\nimport scipy") == ["scipy"]


def test_the_listed_help_is_each_commands_own():
    """``oswec --help`` lists :data:`oswec_ros.cli.COMMANDS`' one-line helps without loading the
    commands: each must be the command's own, and each module must register its command."""
    from oswec_ros.cli import COMMANDS, loaded_command

    for name, (_, short_help) in COMMANDS.items():
        assert loaded_command(name).get_short_help_str(limit=1000) == short_help, name


# ------------------------------------------------------------------ ROS 2 packages
def ros_dependencies(pyproject: dict) -> list[str]:
    """The Python names of pyproject's ``ros-jazzy-*`` requirements (ros-jazzy-foo-bar[x]==1 -> foo_bar),
    build requirements and optional dependencies included."""
    project = pyproject.get("project", {})
    requirements = [*pyproject.get("build-system", {}).get("requires", []), *project.get("dependencies", []),
                    *(r for extra in project.get("optional-dependencies", {}).values() for r in extra)]
    names = []
    for requirement in requirements:
        name = requirement.split("[")[0].split(";")[0].split("=")[0].split("<")[0].split(">")[0].strip()
        if name.startswith("ros-jazzy-"):
            names.append(name.removeprefix("ros-jazzy-").replace("-", "_"))
    return list(dict.fromkeys(names))


def unlisted_ros(names) -> list[str]:
    return [n for n in names if not is_ros(n)]


def test_every_ros_dependency_is_a_listed_ros_package():
    names = ros_dependencies(tomllib.loads(PYPROJECT.read_text()))
    assert "rclpy" in names and "ament_index_python" in names  # the walk reads pyproject's lists
    missing = unlisted_ros(names)
    assert not missing, f"ros-jazzy-* dependencies not in ROS_PACKAGES or ROS_PREFIXES: {missing}"


def test_an_unlisted_ros_dependency_is_caught():
    pyproject = {"build-system": {"requires": ["ros-jazzy-ament-cmake-gtest==2.5.4"]},
                 "project": {"dependencies": ["numpy", "ros-jazzy-rclpy[fastrtps]==7.1.6", "ros-jazzy-nav-msgs>=5"],
                             "optional-dependencies": {"x": ["ros-jazzy-tf2-ros; python_version<'4'"]}}}
    names = ros_dependencies(pyproject)
    assert names == ["ament_cmake_gtest", "rclpy", "nav_msgs", "tf2_ros"]
    assert unlisted_ros(names) == ["nav_msgs", "tf2_ros"]


def test_planted_launch_file_and_index_imports(tmp_path):
    """A ROS 2 launch file may import the launch system; the ament index is a file lookup anywhere;
    the launch system elsewhere is ROS 2 outside its edges."""
    pkg = tmp_path / PACKAGE
    (pkg / "launch").mkdir(parents=True)
    (pkg / "launch" / "twin.launch.py").write_text("from launch import LaunchDescription\nimport launch_ros\n")
    (pkg / "schema.py").write_text("def share():\n    from ament_index_python.packages import get_package_share_directory\n")
    (pkg / "run.py").write_text("from launch_ros.actions import Node\n")
    assert ros_violations(package_imports(pkg)) == [
        "oswec_ros.run line 1: imports launch_ros.actions (ROS 2 belongs in oswec_ros.nodes or oswec_ros.launch)"]
