"""The install registers the package for `ros2 run` and needs nothing exported at run time."""

import os
import subprocess
import sys
from pathlib import Path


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
