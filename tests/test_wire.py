"""The lockstep messages' bytes (oswec_ros.nodes.wire) are rclpy's: both directions, every twin step message.

rclpy's serialisation is the reference: what the wire layer writes deserialises (rclpy) to the
message it was given, and what rclpy writes (its alignment padding not zeroed) decodes to the
message's values, through the general decoder and through a Frame's fast path.
"""

from __future__ import annotations

import math
import struct

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from oswec_interfaces.msg import FlapState, PowerReport, PtoCommand, SeaState
from oswec_ros.nodes.wire import Frame, Layout, Reader, WireError

RUN = "0123456789abcdef0123456789abcdef"


def flap_state(step=12, **values):
    fields = dict(run_id=RUN, step=step, pitch=0.1, pitch_rate=-0.02, torque_pto=-3.5e5, force_total=1.25e6)
    msg = FlapState(**(fields | values))
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 1, 200_000_000, "hinge"
    return msg


def pto_command(**values):
    fields = dict(run_id=RUN, step=12, torque=-3.5e5, control_law="spring_damper", damping=1.2e7, stiffness=-2e5,
                  torque_limit=5e5, gain_names=["damping", "stiffness"], gain_values=[1.2e7, -2e5])
    msg = PtoCommand(**(fields | values))
    msg.header.stamp.sec, msg.header.frame_id = 3, "hinge"
    return msg


MESSAGES = [
    flap_state(),
    flap_state(step=2**63, surge_top=math.inf, torque_drag=-0.0),
    pto_command(),
    pto_command(gain_names=[], gain_values=[], control_law=""),
    pto_command(control_law="réactif", gain_names=["a", "", "ccc"], gain_values=[1.0, 2.0, 3.0]),
    PowerReport(run_id=RUN, step=3, power=1e5, power_mean=5e4, energy=1e7, capture_factor=0.3),
    SeaState(run_id=RUN, step=3, elevation=-1.2, ramp=0.5, hs=2.5, tp=8.0),
    Clock(),
]


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: type(m).__name__)
def test_what_the_wire_writes_rclpy_reads_back(msg):
    data = Layout(type(msg)).encode_message(msg)
    assert deserialize_message(data, type(msg)) == msg


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: type(m).__name__)
def test_what_rclpy_writes_the_wire_reads(msg):
    layout = Layout(type(msg))
    values = layout.decode_values(serialize_message(msg))
    assert values == layout.decode_values(layout.encode_message(msg))
    decoded = layout.decode(serialize_message(msg))
    for path, value in zip(layout.paths, values):
        got, want = decoded, msg
        for name in path:
            got, want = getattr(got, name), getattr(want, name)
        assert got == value
        assert (list(want) if isinstance(value, (list, tuple)) else want) == \
            (list(value) if isinstance(value, (list, tuple)) else value), path


def test_a_frame_writes_the_numbers_in_place_and_reads_rclpys_bytes():
    """Frame.pack == encode with those numbers; unpack reads rclpy's bytes (padding not zeroed) of a
    message with the same strings, and refuses another run's (None: the general path decides)."""
    layout = Layout(FlapState)
    frame = Frame(layout, layout.decode_values(serialize_message(flap_state())))
    other = flap_state(step=99, pitch=-0.7, torque_total=4.0)
    numbers = frame.unpack(serialize_message(other))
    assert numbers[:3] == [1, 200_000_000, 99] and numbers[3] == -0.7
    assert deserialize_message(frame.pack(numbers), FlapState) == other
    assert frame.values(numbers) == layout.decode_values(serialize_message(other))
    foreign = flap_state()
    foreign.run_id = "f" * 32  # same length, another run
    assert frame.unpack(serialize_message(foreign)) is None
    with pytest.raises(ValueError, match="numbers expected"):
        frame.pack(numbers[:-1])


def test_a_frame_keeps_a_commands_sequences_fixed():
    layout = Layout(PtoCommand)
    frame = Frame(layout, layout.decode_values(serialize_message(pto_command())))
    changed = pto_command(step=13, torque=-1.0, damping=5.0, gain_values=[5.0, -2e5])
    numbers = frame.unpack(serialize_message(changed))
    assert deserialize_message(frame.pack(numbers), PtoCommand) == changed
    assert frame.unpack(serialize_message(pto_command(gain_names=["damping", "stiffnesz"]))) is None
    assert frame.unpack(serialize_message(pto_command(control_law="damper"))) is None


def test_a_reader_takes_the_fast_path_while_the_strings_stay_and_follows_a_change():
    reader = Reader(Layout(PtoCommand))
    first = reader.read(serialize_message(pto_command()))
    frame = reader.frame
    again = reader.read(serialize_message(pto_command(step=13, damping=4.0)))
    assert reader.frame is frame and again.step == 13 and again.damping == 4.0
    assert again.gain_names == first.gain_names == ("damping", "stiffness") and again.header.stamp.sec == 3
    padded = serialize_message(pto_command(step=14)) + b"\x00" * 4  # a writer's final padding: still fast
    assert reader.read(padded).step == 14 and reader.frame is frame
    changed = reader.read(serialize_message(pto_command(control_law="damper", gain_names=["damping"],
                                                        gain_values=[1.0])))
    assert reader.frame is not frame and changed.control_law == "damper" and changed.gain_values == [1.0]


def test_bytes_that_are_not_the_message_are_refused_saying_so():
    layout = Layout(PtoCommand)
    data = serialize_message(pto_command())
    for bad, why in ((data[:len(data) // 2], "truncated"), (b"\x00\x07\x00\x00" + data[4:], "not a CDR message"),
                     (data[:4], "truncated")):
        with pytest.raises(WireError, match=why):
            layout.decode_values(bad)
    bad_string = bytearray(data)
    bad_string[24:28] = struct.pack("<I", 10_000)  # the run id's length (after the stamp and 'hinge'): too long
    with pytest.raises(WireError, match="string of length 10000"):
        layout.decode_values(bytes(bad_string))


def test_big_endian_bytes_are_read():
    data = b"\x00\x00\x00\x00" + struct.pack(">iI", 5, 7)
    clock = Layout(Clock).decode(data)
    assert (clock.clock.sec, clock.clock.nanosec) == (5, 7)


def test_the_plants_and_the_controllers_bytes_carry_their_fields():
    """StepMessages and CommandMessage (the nodes' writers) as rclpy reads them, field by field."""
    from oswec_ros.dynamics import FlapSimulator
    from oswec_ros.hydro.analytic import analytic_hydro
    from oswec_ros.messages import FLAP_FIELDS, command_from_msg, step_output
    from oswec_ros.nodes.convert import CommandMessage, StepMessages, to_time
    from oswec_ros.power import PowerMeter, meter_reading
    from oswec_ros.control import controller_pto
    from oswec_ros.pto import Limits
    from oswec_ros.waves import irregular_wave

    hydro = analytic_hydro()
    wave = irregular_wave(1.5, 7.0, seed=2, water_depth=hydro.water_depth)
    law = controller_pto("damper", {"damping": 3e6}, hydro, 0.1, wave, Limits())
    sim = FlapSimulator(hydro, wave, 0.1)
    for _ in range(7):
        out = sim.step(law.command(sim.state, wave))
    writer = StepMessages(RUN, wave)
    state = deserialize_message(writer.flap_state(out), FlapState)
    assert (state.run_id, state.step, state.header.frame_id, state.header.stamp) == (RUN, 7, "hinge", to_time(out.t))
    assert step_output(state, out.t) == out  # every load term, the power recomputed
    assert [getattr(state, dst) for dst in FLAP_FIELDS.values()] == [getattr(out, src) for src in FLAP_FIELDS]
    assert deserialize_message(writer.clock_at(out.t), Clock).clock == to_time(out.t)
    reading = meter_reading(PowerMeter(), out.t, out.power, flux=2e4, width=18.0)
    power = deserialize_message(writer.power_report(reading, out), PowerReport)
    assert (power.run_id, power.step, power.power, power.energy, power.capture_factor) == \
        (RUN, 7, reading.power, reading.energy, reading.capture_factor)
    sea = deserialize_message(writer.sea_state(out, -0.4, 0.25), SeaState)
    assert (sea.step, sea.elevation, sea.ramp, sea.hs, sea.tp, sea.header.frame_id) == (7, -0.4, 0.25, wave.hs, wave.tp,
                                                                                      "world")
    cmd = law.command(sim.state, wave)
    torque = cmd.torque(out.pitch, out.pitch_rate)
    reply = deserialize_message(CommandMessage().answer(cmd, law, state, torque), PtoCommand)
    assert (reply.run_id, reply.step, reply.header.stamp, reply.control_law) == (RUN, 7, state.header.stamp, law.name)
    assert dict(zip(reply.gain_names, reply.gain_values)) == law.gains
    assert command_from_msg(reply, state) == cmd
