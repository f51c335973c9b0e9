"""The install registers the package for `ros2 run`, needs nothing exported at run time, and
finds its data (config/, data/demo/) in a clone or, installed from a wheel, in share/oswec_ros."""

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from oswec_ros import config


NODES = ["sea_state", "flap_dynamics", "pto_controller", "recorder", "rerun_bridge", "standard_topics"]


def test_ament_index_finds_the_package_and_its_executables():
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    prefix = Path(get_package_prefix("oswec_ros"))
    assert (Path(get_package_share_directory("oswec_ros")) / "package.xml").is_file()
    for node in NODES:
        exe = prefix / "lib" / "oswec_ros" / node
        assert exe.is_file() and os.access(exe, os.X_OK), exe
        assert exe.read_text().startswith("#!/bin/sh")
    assert (Path(get_package_share_directory("oswec_interfaces")) / "msg" / "FlapState.msg").is_file()


def test_messages_import_with_nothing_exported(tmp_path):
    """A bare environment (no LD_LIBRARY_PATH, AMENT_PREFIX_PATH, PYTHONPATH, activated venv)."""
    code = ("from oswec_interfaces.msg import FlapState; "
            "from rclpy.serialization import serialize_message; "
            "from ament_index_python.packages import get_package_prefix; "
            "print(len(serialize_message(FlapState())), get_package_prefix('oswec_ros'))")
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=60, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    size, prefix = out.stdout.split()
    assert int(size) > 0 and Path(prefix) == Path(sys.prefix)


def test_venv_comes_first_when_a_ros_setup_file_set_the_prefix_path(tmp_path):
    """A sourced system ROS sets AMENT_PREFIX_PATH; the venv's packages must still be found."""
    code = "from ament_index_python.packages import get_package_prefix; print(get_package_prefix('oswec_ros'))"
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "AMENT_PREFIX_PATH": "/opt/ros/jazzy"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()) == Path(sys.prefix)


def test_ros2_run_stub_starts_without_an_activated_venv(tmp_path):
    """The lib/oswec_ros/<node> stub runs the venv's python even with a bare PATH."""
    from ament_index_python.packages import get_package_prefix
    stub = Path(get_package_prefix("oswec_ros")) / "lib" / "oswec_ros" / "sea_state"
    # a sourced system ROS's PYTHONPATH must not shadow the venv's rclpy
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "ROS_LOG_DIR": str(tmp_path),
           "PYTHONPATH": str(tmp_path)}
    (tmp_path / "rclpy").mkdir()
    (tmp_path / "rclpy" / "__init__.py").write_text("raise ImportError('shadowing rclpy')")
    link = tmp_path / "sea_state_link"
    link.symlink_to(stub)
    out = subprocess.run([str(link), "--help"], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "sea_state" in out.stdout


def test_console_scripts_exist():
    bindir = Path(sys.executable).parent
    for node in NODES:
        assert (bindir / f"oswec-{node.replace('_', '-')}").is_file()
    assert (bindir / "oswec").is_file()


def test_data_tree_is_the_clone_here_and_share_when_installed():
    repo = Path(__file__).resolve().parents[1]
    assert config.REPO_ROOT == repo and config.CONFIG_DIR == repo / "config"  # a clone: the repo layout
    assert config.INSTALLED_DATA_ROOT == Path(sys.prefix) / "share" / "oswec_ros"  # beside package.xml
    cmake = (repo / "CMakeLists.txt").read_text()
    assert "install(DIRECTORY config DESTINATION share/oswec_ros)" in cmake
    assert "install(DIRECTORY data/demo DESTINATION share/oswec_ros/data)" in cmake


def test_relative_device_paths_resolve_against_the_cwd_first_then_the_packaged_config(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    packaged = config.CONFIG_DIR / "devices" / "wecsim_oswec.yaml"
    assert config.resolve_data_path("config/devices/wecsim_oswec.yaml") == packaged
    assert config.resolve_data_path("devices/wecsim_oswec.yaml") == packaged
    assert config.load_device("config/devices/wecsim_oswec.yaml").name == config.load_device(packaged).name
    own = tmp_path / "config" / "devices" / "wecsim_oswec.yaml"
    own.parent.mkdir(parents=True)
    own.write_text(packaged.read_text().replace("wecsim_oswec", "my_flap", 1))
    assert config.resolve_data_path("config/devices/wecsim_oswec.yaml") == Path("config/devices/wecsim_oswec.yaml")
    assert config.load_device("config/devices/wecsim_oswec.yaml").name != config.load_device(packaged).name
    with pytest.raises(config.ConfigError, match="nothing.yaml"):
        config.load_device("nothing.yaml")


def _run(cmd, **kw):
    out = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert out.returncode == 0, f"{cmd}: {out.stdout[-2000:]}\n{out.stderr[-4000:]}"
    return out


@pytest.mark.slow
def test_wheel_installs_and_runs_from_any_folder(tmp_path):
    """`pip install .` (a wheel, not editable) into a fresh venv: `oswec --help` and `oswec simulate`
    with the packaged device, run from a folder outside the clone. The venv borrows the
    dependencies of this one (its site-packages as a plain path entry, after the wheel's own
    files; the .pth files there, which hold this clone's editable hook, are not run)."""
    repo = Path(__file__).resolve().parents[1]
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", repo, "--no-deps", "-q", "-w", wheels], timeout=1800)
    wheel = next(wheels.glob("oswec_ros-*.whl"))
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], timeout=120)
    site = venv / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    (site / "zz_project_dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    _run([sys.executable, "-m", "pip", "--python", venv / "bin" / "python", "install", "--no-deps", "-q", wheel],
         timeout=600)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "MPLBACKEND": "Agg",
           "OSWEC_HYDRO_CACHE": os.environ.get("OSWEC_HYDRO_CACHE", str(tmp_path / "hydro"))}
    where = _run([venv / "bin" / "python", "-c", "import oswec_ros, oswec_ros.config as c; "
                  "print(oswec_ros.__file__); print(c.CONFIG_DIR)"], cwd=elsewhere, env=env, timeout=120)
    module, config_dir = where.stdout.split()
    assert Path(module).is_relative_to(site), module
    assert Path(config_dir) == venv / "share" / "oswec_ros" / "config"
    for name in ("sites.yaml", "devices/wecsim_oswec.yaml", "twin/default.yaml", "study/caspian.yaml"):
        assert (Path(config_dir) / name).is_file(), name
    assert (venv / "share" / "oswec_ros" / "data" / "demo" / "caspian_demo_hindcast.nc").is_file()
    assert (venv / "share" / "oswec_interfaces" / "msg" / "FlapState.msg").is_file()
    assert "simulate" in _run([venv / "bin" / "oswec", "--help"], cwd=elsewhere, env=env, timeout=120).stdout
    sim = _run([venv / "bin" / "oswec", "simulate", "--device", "config/devices/wecsim_oswec.yaml", "--wave",
                "regular", "--height", "1", "--period", "8", "--duration", "20", "--ramp", "5", "--no-progress",
                "--json", "summary.json"], cwd=elsewhere, env=env, timeout=1800)
    assert (elsewhere / "summary.json").is_file(), sim.stdout
