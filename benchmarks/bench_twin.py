"""Benchmark of the ROS 2 twin: lockstep steps/s (three processes, one process), realtime jitter.

Usage: python benchmarks/bench_twin.py [--steps 4000] [--realtime-seconds 30] [--device PATH]
                                      [--standard-topics-only] [--baseline-only] [--repeats 3]
                                      [--array FILE] [--python-only]
Targets (issue 6): >= 1000 steps/s with three processes, >= 2000 in one process;
realtime p99 jitter <= 5 ms. Also the cost of the standard_topics node (issue 17): lockstep
steps/s with and without it, runs alternated, medians and their ratio.

Baseline (issue 19), in the same run: an rclpy ping-pong between 2 processes (a FlapState out,
a PtoCommand back, the twin's messages and step QoS, EventsExecutor when rclpy has it), round
trips/s, alternated with lockstep twin runs; prints both medians and their ratio (target >= 0.8).
The 1-minute load average is printed at the start. ``--python-only``: the nodes' Python per
step piece by piece in this process, beside rclpy's message conversions (what the nodes skip
by writing and reading the step messages as bytes, oswec_ros/nodes/wire.py).

``--array FILE`` (issue 18): the array twin instead, N flaps, one pto_controller process per flap:
lockstep steps/s (median of the repeats) and realtime jitter, beside the single flap's lockstep
rate in the same run (its device: the array's design).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from oswec_ros.config import CONFIG_DIR  # noqa: E402
from oswec_ros.nodes import launch  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def config(device: Path, *overrides: str, array: Path | None = None) -> launch.TwinConfig:
    plant = [f"/**.device={device}"] + ([f"/**.array={array}"] if array else [])
    return launch.TwinConfig(CONFIG_DIR / "twin" / "default.yaml", [*plant, *overrides])


def lockstep(device: Path, steps: int, in_process: bool, extra: tuple[str, ...] = (),
             array: Path | None = None) -> dict:
    cfg = config(device, f"flap_dynamics.duration={steps * 0.1}", array=array)
    work = Path(tempfile.mkdtemp(prefix="bench-twin-"))
    if in_process:
        return launch.run_in_process(cfg, work_dir=work, extra_nodes=extra).summary
    return launch.run_processes(cfg, work_dir=work, env=launch.ros_environment(log_dir=str(work)),
                                extra_nodes=extra).summary


def standard_topics_cost(device: Path, steps: int, repeats: int) -> None:
    """Lockstep steps/s (separate processes) without and with standard_topics, alternated."""
    rates = {(): [], ("standard_topics",): []}
    for _ in range(repeats):
        for extra in rates:
            rates[extra].append(lockstep(device, steps, in_process=False, extra=extra)["steps_per_second"])
    without, with_ = (statistics.median(r) for r in rates.values())
    print(f"lockstep without standard_topics: {without:8.0f} steps/s (median of {repeats}: "
          f"{', '.join(f'{r:.0f}' for r in rates[()])})")
    print(f"lockstep with standard_topics:    {with_:8.0f} steps/s (median of {repeats}: "
          f"{', '.join(f'{r:.0f}' for r in rates[('standard_topics',)])})   ratio {with_ / without:.3f}")


PING, PONG = "/bench_ping", "/bench_pong"


def _ping_pong_node(name: str):
    import rclpy

    rclpy.init()
    return rclpy, rclpy.create_node(name)


def _executor(node):
    """The twin's executor (EventsExecutor when rclpy has it), given the node once its
    publishers and subscriptions exist (the EventsExecutor takes them at add_node)."""
    from oswec_ros.nodes.base import make_executor

    executor = make_executor()
    executor.add_node(node)
    return executor


def pong() -> None:
    """The answering process: one PtoCommand back for each FlapState, until it is killed."""
    from oswec_interfaces.msg import FlapState, PtoCommand

    from oswec_ros.nodes.base import STEP_QOS

    rclpy, node = _ping_pong_node("bench_pong")
    publisher = node.create_publisher(PtoCommand, PONG, STEP_QOS)
    reply = PtoCommand()

    def on_ping(msg):
        reply.step = msg.step
        publisher.publish(reply)

    node.create_subscription(FlapState, PING, on_ping, STEP_QOS)
    executor = _executor(node)
    print("ready", flush=True)
    while True:  # spin_once: the EventsExecutor's spin() delivers nothing here (rclpy 7.1.6)
        executor.spin_once(timeout_sec=1.0)


def ping_pong(round_trips: int) -> float:
    """Round trips/s of a FlapState -> PtoCommand exchange with a second process."""
    from oswec_interfaces.msg import FlapState, PtoCommand

    from oswec_ros.nodes.base import STEP_QOS

    child = subprocess.Popen([sys.executable, __file__, "--pong"], stdout=subprocess.PIPE, text=True,
                             env=dict(os.environ))
    try:
        child.stdout.readline()
        rclpy, node = _ping_pong_node("bench_ping")
        publisher = node.create_publisher(FlapState, PING, STEP_QOS)
        ping, state = FlapState(), {"expected": 0, "t0": 0.0, "t1": 0.0}

        def on_pong(msg):
            if msg.step != state["expected"]:
                return  # a second answer to the step-0 pings sent while the processes discover each other
            if msg.step == 0:
                state["t0"] = time.perf_counter()  # the first round trip waits for discovery: not timed
            if msg.step == round_trips:
                state["t1"] = time.perf_counter()
            else:
                ping.step = msg.step + 1
                publisher.publish(ping)
            state["expected"] += 1

        node.create_subscription(PtoCommand, PONG, on_pong, STEP_QOS)
        executor = _executor(node)
        deadline = time.monotonic() + 30.0
        while state["expected"] == 0 and time.monotonic() < deadline:  # until the pong process answers
            publisher.publish(ping)
            executor.spin_once(timeout_sec=0.1)
        while state["expected"] <= round_trips and time.monotonic() < deadline + 60.0:
            executor.spin_once(timeout_sec=0.1)
        node.destroy_node()
        rclpy.shutdown()
    finally:
        child.kill()
        child.wait()
    if state["expected"] <= round_trips:
        raise RuntimeError(f"ping-pong stalled after {state['expected']} of {round_trips} round trips")
    return round_trips / (state["t1"] - state["t0"])


def baseline(device: Path, steps: int, repeats: int) -> None:
    """Lockstep twin (three processes) against the ping-pong round-trip rate, alternated."""
    pings, twin = [], []
    for _ in range(repeats):
        pings.append(ping_pong(steps))
        twin.append(lockstep(device, steps, in_process=False)["steps_per_second"])
    p, t = statistics.median(pings), statistics.median(twin)
    print(f"rclpy ping-pong, 2 processes:  {p:8.0f} round trips/s (median of {repeats}: "
          f"{', '.join(f'{r:.0f}' for r in pings)})")
    paired = [a / b for a, b in zip(twin, pings)]  # each twin run against the ping-pong just before it
    print(f"twin lockstep, 3 processes:    {t:8.0f} steps/s (median of {repeats}: "
          f"{', '.join(f'{r:.0f}' for r in twin)})   ratio {t / p:.2f} (target >= 0.8); paired ratios "
          f"{', '.join(f'{r:.2f}' for r in paired)}, median {statistics.median(paired):.2f}")


def node_python(device: Path, steps: int) -> None:
    """The nodes' Python on the lockstep's critical path, piece by piece, in this process (no DDS):
    the plant's SteppingPolicy, readers and frames and the controller's law stepped ``steps`` times,
    beside rclpy's own conversions of the same messages (serialise_message / deserialize_message,
    what publish and a take cost a node using message objects). Medians per step [us]."""
    from rclpy.serialization import deserialize_message, serialize_message

    from oswec_interfaces.msg import FlapState, PtoCommand
    from oswec_ros.config import load_device
    from oswec_ros.hydro import get_hydro
    from oswec_ros.messages import command_from_msg, flap_motion, invalid_flap_state
    from oswec_ros.nodes.convert import FLAP_STATE, PTO_COMMAND, CommandMessage, RunGate, StepMessages
    from oswec_ros.nodes.wire import Reader
    from oswec_ros.control import Limits, controller_pto, pto_controller
    from oswec_ros.stepping import SteppingPolicy
    from oswec_ros.waves import SeaAtSteps, irregular_wave

    dev = load_device(device)
    hydro, run_id = get_hydro(dev), "0" * 32
    wave = irregular_wave(2.5, 8.0, seed=1, water_depth=dev.water_depth, ramp_time=100.0)
    policy = SteppingPolicy(hydro, wave, 0.1, steps, now=time.monotonic(), run_id=run_id, foreign={},
                            energy_flux=1e4, width=dev.flap.width, mode="lockstep",
                            command_timeout=2.0, fallback="zero")
    writer, sea, gate, law = StepMessages(run_id, wave), SeaAtSteps(wave, 0.1), RunGate(run_id), \
        controller_pto(*pto_controller(dev.pto), hydro, 0.1, wave, Limits.of_pto(dev.pto))
    answers, states, commands = CommandMessage(), Reader(FLAP_STATE), Reader(PTO_COMMAND)
    times: dict[str, list[int]] = {}
    clock = time.perf_counter_ns
    out = policy.begin(time.monotonic())[0]
    for _ in range(steps - 1):
        state_bytes = writer.flap_state(out)
        t0 = clock()
        msg = states.read(state_bytes)
        t1 = clock()
        gate.admit("/flap_state", msg.run_id)
        invalid_flap_state(msg)
        motion = flap_motion(msg)
        cmd = law.command(motion, wave)
        t2 = clock()
        command_bytes = answers.answer(cmd, law, msg, cmd.torque(motion.pitch, motion.pitch_rate))
        t3 = clock()
        reply = commands.read(command_bytes)
        t4 = clock()
        gate.admit("/pto_command", reply.run_id)
        core = command_from_msg(reply, out if reply.step == out.step else None)
        t5 = clock()
        step = policy.on_command(reply.step, core, time.monotonic(), reply.control_law,
                                 dict(zip(reply.gain_names, reply.gain_values)))
        t6 = clock()
        out = step.outputs[0]
        writer.flap_state(out)
        t7 = clock()
        writer.clock_at(out.t), writer.power_report(policy.readings[0], out), writer.sea_state(out, *sea.at(out.step))
        t8 = clock()
        rclpy_state = deserialize_message(state_bytes, FlapState)
        t9 = clock()
        serialize_message(rclpy_state)
        t10 = clock()
        rclpy_command = deserialize_message(command_bytes, PtoCommand)
        t11 = clock()
        serialize_message(rclpy_command)
        t12 = clock()
        for name, ns in (("controller: read the state", t1 - t0), ("controller: checks and law", t2 - t1),
                         ("controller: the command's bytes", t3 - t2), ("plant: read the command", t4 - t3),
                         ("plant: command check", t5 - t4), ("plant: SteppingPolicy.on_command", t6 - t5),
                         ("plant: the state's bytes", t7 - t6), ("plant: /clock, /power, /sea_state bytes", t8 - t7),
                         ("rclpy: deserialise a FlapState", t9 - t8), ("rclpy: serialise a FlapState", t10 - t9),
                         ("rclpy: deserialise a PtoCommand", t11 - t10), ("rclpy: serialise a PtoCommand", t12 - t11)):
            times.setdefault(name, []).append(ns)
    print(f"the nodes' Python per lockstep step, in one process ({steps} steps, medians):")
    for name, ns in times.items():
        print(f"  {name:42s} {statistics.median(ns) / 1e3:6.1f} us")


def realtime(device: Path, seconds: float, array: Path | None = None) -> dict:
    cfg = config(device, "flap_dynamics.mode=realtime", f"flap_dynamics.duration={seconds}", array=array)
    work = Path(tempfile.mkdtemp(prefix="bench-twin-"))
    return launch.run_processes(cfg, work_dir=work, env=launch.ros_environment(log_dir=str(work))).summary


def array_twin(array: Path, steps: int, seconds: float, repeats: int) -> None:
    """The array twin's lockstep rate and realtime jitter, the single flap's rate alternated with it."""
    from oswec_ros.array.layout import load_array
    loaded = load_array(array)
    device = Path(loaded.device_source)
    launch.prepare_hydro({"device": str(device), "array": str(array)})
    launch.prepare_hydro({"device": str(device)})
    rates, single = [], []
    for _ in range(repeats):
        rates.append(lockstep(device, steps, in_process=False, array=array)["steps_per_second"])
        single.append(lockstep(device, steps, in_process=False)["steps_per_second"])
    rt = realtime(device, seconds, array=array)
    n = loaded.n_flaps
    print(f"array twin, {n} flaps ({n + 2} processes), lockstep: {statistics.median(rates):8.0f} steps/s "
          f"(median of {repeats}: {', '.join(f'{r:.0f}' for r in rates)})")
    print(f"single flap (3 processes), lockstep:     {statistics.median(single):8.0f} steps/s "
          f"(median of {repeats}: {', '.join(f'{r:.0f}' for r in single)})")
    print(f"array realtime jitter over {rt['steps']} steps: p50 {1e3 * rt['jitter_p50']:.2f} ms, "
          f"p99 {1e3 * rt['jitter_p99']:.2f} ms, max {1e3 * rt['jitter_max']:.2f} ms   (single flap's target "
          f"p99 <= 5 ms); faults {rt['faults']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--realtime-seconds", type=float, default=30.0)
    ap.add_argument("--device", type=Path, default=REPO / "tests" / "data" / "coarse_device.yaml")
    ap.add_argument("--standard-topics-only", action="store_true", help="only the standard_topics cost")
    ap.add_argument("--baseline-only", action="store_true", help="only the ping-pong baseline and lockstep")
    ap.add_argument("--python-only", action="store_true",
                    help="only the nodes' Python per step, in this process, beside rclpy's conversions")
    ap.add_argument("--repeats", type=int, default=3, help="alternating runs of each contender")
    ap.add_argument("--array", type=Path, help="benchmark the array twin of this array file instead")
    ap.add_argument("--pong", action="store_true", help=argparse.SUPPRESS)  # the ping-pong's second process
    args = ap.parse_args()
    if args.pong:
        pong()
        return
    os.environ.update(launch.ros_environment())  # one ROS domain, held, for every process of this run
    load = os.getloadavg()
    print(f"twin benchmark: {args.steps} steps, {os.cpu_count()} cores, load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at start")
    if args.array:
        array_twin(args.array, args.steps, args.realtime_seconds, args.repeats)
        return
    launch.prepare_hydro({"device": str(args.device)})
    if args.python_only:
        node_python(args.device, args.steps)
        return
    baseline(args.device, args.steps, args.repeats)
    if args.baseline_only:
        return
    standard_topics_cost(args.device, args.steps, args.repeats)
    if args.standard_topics_only:
        return
    three = lockstep(args.device, args.steps, in_process=False)
    one = lockstep(args.device, args.steps, in_process=True)
    rt = realtime(args.device, args.realtime_seconds)
    print(f"lockstep, three processes: {three['steps_per_second']:8.0f} steps/s "
          f"({three['steps']} steps in {three['wall_time']:.2f} s)   target >= 1000")
    print(f"lockstep, one process:     {one['steps_per_second']:8.0f} steps/s "
          f"({one['steps']} steps in {one['wall_time']:.2f} s)   target >= 2000")
    print(f"realtime jitter over {rt['steps']} steps: p50 {1e3 * rt['jitter_p50']:.2f} ms, "
          f"p99 {1e3 * rt['jitter_p99']:.2f} ms, max {1e3 * rt['jitter_max']:.2f} ms   target p99 <= 5 ms; "
          f"faults {rt['faults']}")


if __name__ == "__main__":
    main()
