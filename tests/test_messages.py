"""Every custom message builds, serializes and deserializes intact, and travels between nodes."""

import math
import time

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from oswec_interfaces.msg import FlapState, PowerReport, PtoCommand, SeaState, WaveSpectrum  # noqa: E402

SAMPLES = {
    WaveSpectrum: dict(kind="jonswap", frequencies=[0.5, 1.0, 1.5], amplitudes=[0.1, 0.2, 0.05],
                       phases=[0.0, 1.0, -2.0], direction=0.1, seed=42, hs=2.5, tp=8.0,
                       water_depth=10.9, ramp_time=100.0, energy_flux=24000.0),
    SeaState: dict(step=7, elevation=-0.31, ramp=0.5, hs=2.5, tp=8.0),
    FlapState: dict(step=3, pitch=0.1, pitch_rate=-0.02, pitch_acceleration=0.003, surge_top=1.1,
                    torque_excitation=1e6, torque_radiation=-2e5, torque_added_mass=-3e5,
                    torque_hydrostatic=-6.4e5, torque_pto=-240.0, torque_total=-1.4e5,
                    force_excitation=1e5, force_radiation=-2e4, force_added_mass=-3e4,
                    force_hydrostatic=0.0, force_pto=-20.0, force_total=5e4),
    PtoCommand: dict(step=3, torque=-240.0, control_law="damper", damping=12000.0, stiffness=0.0,
                     torque_offset=0.0, torque_limit=math.inf, gain_names=["damping"],
                     gain_values=[12000.0]),
    PowerReport: dict(step=3, power=4.8, power_mean=3.9, energy=120.0, wave_power_per_metre=24000.0,
                      capture_width=1.6e-4, capture_factor=9e-6),
}


def build(cls):
    msg = cls(**SAMPLES[cls])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 300_000_000
    msg.header.frame_id, msg.run_id = "world", "0123abcd"
    return msg


def fields_of(msg):
    return {name: list(v) if hasattr(v, "__len__") and not isinstance(v, str) else v
            for name, v in ((n, getattr(msg, n)) for n in SAMPLES[type(msg)])}


@pytest.mark.parametrize("cls", list(SAMPLES), ids=lambda c: c.__name__)
def test_serialize_round_trip(cls):
    msg = build(cls)
    back = deserialize_message(serialize_message(msg), cls)
    assert fields_of(back) == fields_of(msg)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (12, 300_000_000)
    assert (back.header.frame_id, back.run_id) == ("world", "0123abcd")


@pytest.mark.parametrize("cls", list(SAMPLES), ids=lambda c: c.__name__)
def test_every_field_documents_its_unit(cls):
    """The .msg sources carry a comment on every field (units or [-])."""
    from ament_index_python.packages import get_package_share_directory
    path = f"{get_package_share_directory('oswec_interfaces')}/msg/{cls.__name__}.msg"
    for line in open(path):
        code = line.split("#")[0].strip()
        if code:
            assert "#" in line, f"{path}: field without a comment: {line!r}"


def test_publisher_and_subscriber_exchange_every_type():
    rclpy.init()
    try:
        pub_node, sub_node = rclpy.create_node("t_pub"), rclpy.create_node("t_sub")
        received = {}
        pubs = {}
        for cls in SAMPLES:
            topic = f"/test_{cls.__name__.lower()}"
            pubs[cls] = pub_node.create_publisher(cls, topic, 10)
            sub_node.create_subscription(cls, topic, lambda m, c=cls: received.setdefault(c, m), 10)
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(pub_node)
        executor.add_node(sub_node)
        deadline = time.monotonic() + 20.0
        while len(received) < len(SAMPLES) and time.monotonic() < deadline:
            for cls, pub in pubs.items():
                if cls not in received:
                    pub.publish(build(cls))
            executor.spin_once(timeout_sec=0.05)
        assert set(received) == set(SAMPLES), f"not received: {set(SAMPLES) - set(received)}"
        for cls, msg in received.items():
            assert fields_of(msg) == fields_of(build(cls))
    finally:
        rclpy.try_shutdown()
