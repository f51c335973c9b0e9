"""The controller workbench in the twin (issue 16): a user's Controller runs in pto_controller with
the headless numbers, an external node drives the plant through the lockstep protocol
(`oswec twin --no-controller`), torque commands are applied, and a second controller is refused."""

import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from oswec_ros.config import CONFIG_DIR

REPO = Path(__file__).resolve().parents[1]
DEVICE = CONFIG_DIR / "devices" / "wecsim_oswec.yaml"  # shipped hydro database: no BEM
DURATION, RAMP = 30.0, 10.0  # [s]


def _docs_controller(folder: Path) -> str:
    """The contract's example, taken from docs/control.md as a user would copy it: its spec."""
    text = (REPO / "docs" / "control.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert "class MyController(Controller)" in code
    (folder / "my_controller.py").write_text(code)
    return f"{folder / 'my_controller.py'}:MyController"


def _headless(tmp_path, controller: str, params: list[str]) -> dict:
    from oswec_ros.commands import simulate

    from oswec_ros.control import parse_params
    from oswec_ros.spec import RunSpec

    out = tmp_path / "headless.json"
    spec = RunSpec(device=DEVICE, wave={"ramp_time": RAMP}, settings={"duration": DURATION}, controller=controller,
                   controller_params=parse_params(params))
    assert simulate.run(spec, json_path=out, progress=False) == 0
    return json.loads(out.read_text())


def _twin_args(json_out: Path, *extra) -> list[str]:
    return ["twin", "--device", str(DEVICE), "--no-record", "--no-standard-topics", "--duration", str(DURATION),
            "--ramp", str(RAMP), "--json", str(json_out), *extra]


@pytest.mark.ros
def test_a_controller_from_the_docs_gives_the_headless_numbers_in_the_twin(tmp_path):
    from oswec_ros.cli import app

    spec = _docs_controller(tmp_path)
    headless = _headless(tmp_path, spec, ["damping=2e6"])
    twin_json = tmp_path / "twin.json"
    res = CliRunner().invoke(app, _twin_args(twin_json, "--controller", spec, "--controller-param", "damping=2e6"))
    assert res.exit_code == 0, res.output
    twin = json.loads(twin_json.read_text())
    assert headless["pto"] == "my_controller" and twin["run"]["pto"] == "my_controller"
    assert twin["run"]["mean_power"] == pytest.approx(headless["mean_power"], rel=1e-9)
    assert twin["run"]["mean_power"] > 1e3  # [W]: a real run, not two zeros
    assert twin["controller"]["commands"] == round(DURATION / 0.1) + 1  # the last state is answered too
    assert "controller " in res.output and "ms mean" in res.output


@pytest.mark.ros
def test_a_bad_controller_is_refused_before_the_twin_starts(tmp_path):
    from oswec_ros.cli import app

    res = CliRunner().invoke(app, _twin_args(tmp_path / "t.json", "--controller", f"{tmp_path}/none.py:Nope"),
                             env={"COLUMNS": "400"})
    assert res.exit_code == 2 and "none.py" in res.output and "starting the twin" not in res.output
    res = CliRunner().invoke(app, _twin_args(tmp_path / "t.json", "--no-controller", "--controller", "mpc"))
    assert res.exit_code == 2 and "--no-controller" in res.output


class _ExternalController:
    """A small rclpy node from the test: answers each /flap_state with a torque command (gains 0,
    ``torque = -damping * pitch_rate``), counts /power, as docs/control.md tells a user to."""

    def __init__(self, damping: float, join_after_clock: bool = False):
        import rclpy
        from rosgraph_msgs.msg import Clock

        from oswec_interfaces.msg import FlapState, PowerReport, PtoCommand
        from oswec_ros.nodes.base import STEP_QOS

        self.damping, self.powers, self.pub = damping, [], None
        self.node = rclpy.create_node("my_controller")
        _LIVE_NODES.append(self.node)
        self._make_pub = lambda: self.node.create_publisher(PtoCommand, "/pto_command", STEP_QOS)
        self.PtoCommand = PtoCommand
        self.node.create_subscription(FlapState, "/flap_state", self.on_state, STEP_QOS)
        self.node.create_subscription(PowerReport, "/power", lambda m: self.powers.append(m.power), STEP_QOS)
        if join_after_clock:  # join a running twin: a second controller
            self.node.create_subscription(Clock, "/clock", self.on_clock, STEP_QOS)
        else:
            self.pub = self._make_pub()

    def on_clock(self, msg) -> None:
        if self.pub is None and msg.clock.sec >= 2:
            self.pub = self._make_pub()

    def on_state(self, msg) -> None:
        if self.pub is not None:
            self.pub.publish(self.PtoCommand(header=msg.header, run_id=msg.run_id, step=msg.step,
                                             torque=-self.damping * msg.pitch_rate))

    def spin_while(self, proc, timeout: float = 300.0) -> None:
        from oswec_ros.nodes.base import make_executor

        executor = make_executor()
        executor.add_node(self.node)
        deadline = time.monotonic() + timeout
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)


def _twin_process(tmp_path, *args):
    from oswec_ros.nodes.launch import ros_environment

    cmd = [sys.executable, "-m", "oswec_ros.cli", *_twin_args(tmp_path / "twin.json", *args)]
    return subprocess.Popen(cmd, env={**ros_environment(log_dir=str(tmp_path)), "COLUMNS": "400"},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


_LIVE_NODES = []  # this file's rclpy nodes: destroyed after each test, passed or failed


@pytest.fixture
def rclpy_context():
    """rclpy for one test; its nodes destroyed after it whatever happened (a node left alive would
    be a second controller on the session's ROS domain for every later test)."""
    import rclpy
    rclpy.init()
    yield
    while _LIVE_NODES:
        _LIVE_NODES.pop().destroy_node()
    rclpy.try_shutdown()


HELD_DAMPER = """
from oswec_ros.control import Controller

class HeldDamper(Controller):
    def __init__(self, damping=1.0, **params):
        super().__init__(**params)
        self.damping = damping
    def command(self, obs):
        return -self.damping * obs.pitch_rate
"""


@pytest.mark.ros
def test_no_controller_an_external_node_drives_the_plant_with_torque_commands(tmp_path, rclpy_context):
    """`--no-controller`: no pto_controller; our node's torque commands are applied (the run equals a
    headless held-torque damper to 1e-9) and /power still comes, from the plant."""
    damping = 2.0e6
    (tmp_path / "held.py").write_text(HELD_DAMPER)
    headless = _headless(tmp_path, f"{tmp_path / 'held.py'}:HeldDamper", [f"damping={damping}"])
    ours = _ExternalController(damping)
    proc = _twin_process(tmp_path, "--no-controller")
    ours.spin_while(proc)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, out
    assert "no pto_controller (--no-controller)" in out
    twin = json.loads((tmp_path / "twin.json").read_text())
    assert twin["run"]["mean_power"] == pytest.approx(headless["mean_power"], rel=1e-9)
    assert twin["run"]["max_abs_torque_pto"] > 1e4  # [N m]: the torque was applied, not dropped
    assert len(ours.powers) == round(DURATION / 0.1) + 1 and max(ours.powers) > 0


@pytest.mark.ros
def test_a_second_controller_ends_the_run_refused(tmp_path, rclpy_context):
    """pto_controller runs; our node joins at t = 2 s and answers too: the plant ends the run at the
    first doubly answered step (exit 1, incomplete), saying why, instead of letting them race."""
    intruder = _ExternalController(1.0e6, join_after_clock=True)
    proc = _twin_process(tmp_path, "--mode", "realtime", "--set", "flap_dynamics.realtime_priority=0")
    intruder.spin_while(proc)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 1, out
    twin = json.loads((tmp_path / "twin.json").read_text())
    assert not twin["complete"] and twin["faults"]["refused"] == 1
    assert "two controllers are commanding the flap" in twin["fault_examples"]["refused"][0]
    assert "REFUSED" in out and twin["steps"] < round(DURATION / 0.1)


def test_torque_commands_and_their_limits_follow_the_protocol():
    """messages.command_from_msg: gains 0 = a torque command; limit 0 = none; a torque field that
    disagrees with the gains is refused, not one of them dropped."""
    from types import SimpleNamespace

    from oswec_ros.messages import command_from_msg

    def msg(**kw):
        base = dict(step=3, torque=0.0, damping=0.0, stiffness=0.0, torque_offset=0.0, torque_limit=0.0)
        return SimpleNamespace(**{**base, **kw})

    state = SimpleNamespace(pitch=0.1, pitch_rate=-0.2)
    cmd = command_from_msg(msg(torque=5.0e5), state)
    assert cmd.torque(0.3, 1.0) == 5.0e5 and math.isinf(cmd.torque_limit)
    assert command_from_msg(msg(torque=5.0e5, torque_limit=1.0e5)).torque(0.0, 0.0) == 1.0e5
    law = command_from_msg(msg(damping=1.0e6, torque=2.0e5), state)  # -1e6 * -0.2 = 2e5: agrees
    assert law.damping == 1.0e6
    with pytest.raises(ValueError, match="disagrees with its gains"):
        command_from_msg(msg(damping=1.0e6, torque=0.0), state)
    with pytest.raises(ValueError, match="torque_limit"):
        command_from_msg(msg(torque=1.0, torque_limit=-1.0))
    with pytest.raises(ValueError, match="PtoCommand.torque"):
        command_from_msg(msg(torque=math.nan))


@pytest.mark.ros
def test_the_scorecard_runs_through_the_recorded_lockstep_twin_with_the_headless_numbers(tmp_path):
    from oswec_ros.commands.score import run
    from oswec_ros.record import Bag

    seas = REPO / "config/score/ci.yaml"
    limits = tmp_path / "limits.yaml"
    limits.write_text(f"device: {DEVICE}\ntorque_limit: 5.0e6\n")
    assert run("reactive", [], seas, limits, None, tmp_path / "twin", []) == 0
    assert run("reactive", [], seas, limits, None, tmp_path / "headless", [], headless=True) == 0
    twin, headless = (json.loads((tmp_path / d / "score.json").read_text()) for d in ("twin", "headless"))
    assert twin["runner"].startswith("lockstep twin") and headless["runner"].startswith("headless")
    for a, b in zip(twin["seas"], headless["seas"]):
        assert a["mean_power"] == pytest.approx(b["mean_power"], rel=1e-9)
        assert a["torque_violations"] == 0 and a["torque_p95"] <= 5.0e6
    for sea, bag in twin["bags"].items():
        assert Bag(bag).message_counts()["/pto_command"] > 1000, sea
    # a second scorecard into the same folder would mix its bags with these: refused
    assert run("reactive", [], seas, limits, None, tmp_path / "twin", []) == 2


def test_set_values_read_numbers_as_python_does():
    """`--set /**.torque_limit=2e6` is a number (YAML 1.1 alone reads a string)."""
    from oswec_ros.commands.twin import DEFAULT_CONFIG
    from oswec_ros.nodes.launch import TwinConfig, TwinError

    data = TwinConfig(DEFAULT_CONFIG, ["/**.torque_limit=2e6", "flap_dynamics.wait_for=[a, b]"]).parameters()
    assert data["/**"]["ros__parameters"]["torque_limit"] == 2.0e6
    assert data["flap_dynamics"]["ros__parameters"]["wait_for"] == ["a", "b"]
    with pytest.raises(TwinError, match="neither a number nor valid YAML"):
        TwinConfig(DEFAULT_CONFIG, ["flap_dynamics.duration=[1"]).parameters()
