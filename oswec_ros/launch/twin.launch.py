"""The twin for ROS 2's launch tools: ``ros2 launch oswec_ros twin.launch.py [ARG:=VALUE ...]``.

Starts the nodes ``oswec twin`` starts, with the same params file (default: the installed
``share/oswec_ros/config/default.yaml``, a copy of ``config/twin/default.yaml``) and the
parameters the launcher adds to it: flap_dynamics waits for every other node, the followers
(recorder, standard_topics) stop by themselves once the run is over. The launch ends when the
run is over: after the recorder has closed its bag (``record:=true``), else after flap_dynamics.

Arguments: ``params_file``, ``record`` (true), ``bags_dir`` (bags), ``run_name`` (empty =
run-<UTC date-time>), ``standard_topics`` (true), ``foxglove_port`` (0 = off), ``duration``
(empty = the params file's). Nodes keep their own names (no ``name=``: a remapped node name
would also rename the node's hidden batch reader).
"""

import tempfile
import time
from pathlib import Path

import yaml

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = "oswec_ros"
NODES = ("sea_state", "pto_controller")  # then the followers, then flap_dynamics (as `oswec twin`)
RECORDED = ["/clock", "/wave_spectrum", "/sea_state", "/flap_state", "/pto_command", "/power"]
ARGUMENTS = {
    "params_file": ("", "ROS params file of the twin's nodes (empty = share/oswec_ros/config/default.yaml)"),
    "record": ("true", "record the run (recorder node, rosbag2 MCAP)"),
    "bags_dir": ("bags", "folder of the recorded runs"),
    "run_name": ("", "run name: the bag folder (empty = run-<UTC date-time>)"),
    "standard_topics": ("true", "publish /joint_states, /markers, /diagnostics"),
    "foxglove_port": ("0", "Foxglove WebSocket port on 127.0.0.1 of standard_topics (0 = off)"),
    "duration": ("", "simulated time [s] (empty = the params file's)"),
}


def _is_true(value: str) -> bool:
    return value.strip().lower() in ("1", "true", "yes", "on")


def _nodes(context):
    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    params_file = arg["params_file"] or str(
        Path(FindPackageShare(PACKAGE).perform(context)) / "config" / "default.yaml")
    run_name = arg["run_name"] or time.strftime("run-%Y%m%d-%H%M%S", time.gmtime())
    follow = {"stop_with_clock": True}
    followers = {}
    if _is_true(arg["record"]):
        bag = Path(arg["bags_dir"]).resolve() / run_name
        followers["recorder"] = {**follow, "bag": str(bag), "run_name": run_name, "params_file": params_file}
        if _is_true(arg["standard_topics"]):
            followers["recorder"]["topics"] = RECORDED + ["/joint_states", "/markers", "/diagnostics"]
    if _is_true(arg["standard_topics"]):
        followers["standard_topics"] = {**follow, "run_id": run_name, "foxglove_port": int(arg["foxglove_port"])}
    flap = {"wait_for": list(NODES + tuple(followers))}
    if "recorder" in followers:
        flap["summary_path"] = str(Path(followers["recorder"]["bag"]) / "summary.json")
    if arg["duration"]:
        flap["duration"] = float(arg["duration"])
    last = "recorder" if "recorder" in followers else "flap_dynamics"  # its exit ends the launch
    actions = [_node(name, params_file, {}, last) for name in NODES]
    actions += [_node(name, params_file, extra, last) for name, extra in followers.items()]
    return actions + [_node("flap_dynamics", params_file, flap, last)]


def _node(name: str, params_file: str, extra: dict, last: str) -> Node:
    """``name`` with the twin's params file, then ``extra`` in a second file of its own node section:
    rcl applies the files in order, so ``extra`` wins (a dict in ``parameters`` would be ``/**``
    for an unnamed node and lose to the file's node sections; ``ros_arguments`` come before the
    files and lose too)."""
    files = [params_file]
    if extra:
        with tempfile.NamedTemporaryFile("w", prefix=f"oswec_{name}_", suffix=".yaml", delete=False) as f:
            yaml.safe_dump({name: {"ros__parameters": extra}}, f)
        files.append(f.name)
    return Node(package=PACKAGE, executable=name, output="screen", parameters=files,
                on_exit=Shutdown(reason=f"{name} ended: the run is over") if name == last else None)


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGUMENTS.items()] + [OpaqueFunction(function=_nodes)])
