"""The twin's stepping policy without ROS: docs/twin.md's fault table, one test per row, and
lockstep determinism. Wall time is driven by hand, in milliseconds."""

import math

import numpy as np
import pytest

from oswec_ros.chain import simulate
from oswec_ros.dynamics import FlapSimulator
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.pto import ImpedanceCommand, Limits
from oswec_ros.stepping import FALLBACK_BURST, SteppingPolicy
from oswec_ros.waves import regular_wave

HYDRO = analytic_hydro()
WAVE = regular_wave(2.0, 8.0, ramp_time=20.0, water_depth=HYDRO.water_depth)
DT = 0.1  # [s]
DAMPER = ImpedanceCommand(damping=4.0e6)
GOOD = ImpedanceCommand(damping=4.0e6)
ZERO = ImpedanceCommand()


def ms(t_ms: float) -> float:
    """Wall time [s] from milliseconds."""
    return t_ms / 1000.0


def policy(mode="lockstep", n_steps=50, fallback="zero", timeout_ms=2000.0) -> SteppingPolicy:
    """A run that starts at wall time 0 ms."""
    return SteppingPolicy(HYDRO, WAVE, DT, n_steps, now=0.0, mode=mode,
                          command_timeout=ms(timeout_ms), fallback=fallback)


def faults(p: SteppingPolicy) -> dict:
    return {k: v for k, v in p.record.faults.items() if v}


def invalid(**fields) -> str:
    """Why a command with these fields is rejected (as the node passes it on)."""
    with pytest.raises(ValueError) as e:
        ImpedanceCommand(**fields)
    return str(e.value)


# ---------------------------------------------------------------- fault table rows
@pytest.mark.parametrize("kind,expected", [("zero", ZERO), ("hold", GOOD)])
def test_no_command_within_the_timeout_applies_the_fallback_and_continues(kind, expected):
    p = policy(fallback=kind)
    assert p.on_command(0, GOOD, ms(10)).output.step == 1
    assert p.on_tick(ms(2009), controller_connected=True) is None  # 1 ms before the timeout
    step = p.on_tick(ms(2011), controller_connected=True)
    assert step.command == expected and step.output.step == 2
    assert step.fallback == f"step 1: no command within 2.0 s: applying the {kind} fallback torque"
    assert faults(p) == {"fallback": 1}
    assert p.record.fault_examples["fallback"] == ["step 1: no command within 2.0 s"]
    # the timeout counts from the fallback step; the controller's next command is taken as usual
    assert p.on_tick(ms(4010), controller_connected=True) is None
    assert p.on_command(2, GOOD, ms(4010)).output.step == 3
    assert faults(p) == {"fallback": 1}


def test_no_controller_connected_falls_back_at_once_until_one_rejoins():
    p = policy(n_steps=500)
    assert p.steps_per_tick == FALLBACK_BURST  # the node's bound on back-to-back fallback steps
    for k in range(3):
        step = p.on_tick(ms(5), controller_connected=False)
        assert step.command == ZERO and step.output.step == k + 1
        assert step.fallback.startswith(f"step {k}: no controller connected")
    assert p.on_tick(ms(6), controller_connected=True) is None  # a controller is back: wait for it
    assert p.on_command(2, GOOD, ms(7)) is None  # its answer to an old state
    assert p.on_command(3, GOOD, ms(8)).command == GOOD  # it rejoins at the next step
    assert faults(p) == {"fallback": 3, "stale": 1}


def test_realtime_command_missing_at_the_tick_is_late_and_the_last_one_is_held():
    p = policy("realtime")
    assert p.steps_per_tick == 1
    p.on_command(0, GOOD, ms(5))
    assert p.on_tick(ms(100), controller_connected=True).command == GOOD
    step = p.on_tick(ms(200), controller_connected=True)  # no command for step 1
    assert step.command == GOOD and step.fallback is None and step.output.step == 2
    assert faults(p) == {"late": 1}
    assert p.record.fault_examples["late"] == ["step 1: command late, holding the last one"]
    assert p.on_command(1, ZERO, ms(210)) is None  # the late answer, after its tick: stale
    p.on_command(2, ZERO, ms(250))
    assert p.on_tick(ms(300), controller_connected=True).command == ZERO  # on time again
    assert faults(p) == {"late": 1, "stale": 1}


def test_realtime_without_commands_for_the_timeout_falls_back():
    p = policy("realtime", timeout_ms=300.0)
    p.on_command(0, GOOD, ms(5))
    p.on_tick(ms(100), controller_connected=True)  # the command is used: heard at 100 ms
    held = [p.on_tick(ms(t), controller_connected=True).command for t in (200, 300, 399)]
    assert held == [GOOD, GOOD, GOOD] and faults(p) == {"late": 3}
    step = p.on_tick(ms(500), controller_connected=False)
    assert step.command == ZERO and step.fallback.startswith("step 4: no command for 0.3 s")
    assert faults(p) == {"late": 3, "fallback": 1}


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_command_for_another_step_is_ignored_as_stale(mode):
    p = policy(mode)
    assert p.on_command(1, GOOD, ms(5)) is None
    assert p.sim.step_index == 0 and not p.arrived
    assert faults(p) == {"stale": 1}
    assert p.record.fault_examples["stale"] == ["command for step 1 while at step 0"]


@pytest.mark.parametrize("fields,message", [
    (dict(damping=math.nan), "ImpedanceCommand.damping must be a finite number"),
    (dict(stiffness=math.inf), "ImpedanceCommand.stiffness must be a finite number"),
    (dict(torque_limit=0.0), "ImpedanceCommand.torque_limit must be > 0"),
])
def test_invalid_command_is_rejected(fields, message):
    p = policy()
    assert p.on_command(0, invalid(**fields), ms(5)) is None
    assert p.on_command(7, invalid(**fields), ms(6)) is None  # invalid first, whatever its step
    assert p.sim.step_index == 0 and faults(p) == {"rejected": 2}
    assert p.record.fault_examples["rejected"][0].startswith(f"step 0: {message}")
    assert p.on_command(0, GOOD, ms(7)).output.step == 1  # a good one after it is taken


def test_interrupted_run_summarises_the_part_that_ran_as_incomplete():
    p = policy(n_steps=50)
    for k in range(20):
        p.on_command(k, GOOD, ms(k))
    result, summary = p.outcome()
    assert not summary.complete and summary.steps == 20 == p.steps_done
    assert result.dataset.sizes["time"] == 21
    assert "INCOMPLETE" in summary.text()


# ---------------------------------------------------------------- run start and end
def test_realtime_clock_starts_with_the_first_command():
    p = policy("realtime", timeout_ms=1000.0)
    for t in (100, 200, 999):  # start-up latency: step 0 waits, nothing is late
        assert p.on_tick(ms(t), controller_connected=True) is None
    p.on_command(0, GOOD, ms(1050))
    assert p.on_tick(ms(1100), controller_connected=True).command == GOOD
    assert faults(p) == {} and p.tick_times == [ms(1100)]


def test_realtime_without_a_first_command_falls_back_after_the_timeout():
    p = policy("realtime", timeout_ms=1000.0)
    assert p.on_tick(ms(999), controller_connected=False) is None
    step = p.on_tick(ms(1001), controller_connected=False)
    assert step.command == ZERO and step.output.step == 1 and faults(p) == {"fallback": 1}


def test_final_state_is_published_and_the_run_ends():
    p = policy(n_steps=3)
    steps = [p.on_command(k, GOOD, ms(k), "damper", {"damping": 4.0e6}) for k in range(3)]
    assert [s.last for s in steps] == [False, False, True] and steps[-1].output.step == 3
    assert p.finished and p.steps_done == 3 and p.record.outputs[-1] == steps[-1].output
    # after the end nothing steps and nothing is counted
    assert p.on_command(3, GOOD, ms(4)) is None and p.on_command(9, GOOD, ms(4)) is None
    assert p.on_tick(ms(10_000), controller_connected=False) is None
    assert faults(p) == {}
    _, summary = p.outcome()
    assert summary.complete and summary.steps == 3
    assert summary.run.pto == "damper" and summary.run.pto_gains == {"damping": 4.0e6}


def test_realtime_jitter_is_the_tick_spacing_minus_dt():
    p = policy("realtime")
    for k, t in enumerate((100, 201, 299, 400)):
        p.on_command(k, GOOD, ms(t - 50))
        p.on_tick(ms(t), controller_connected=True)
    _, summary = p.outcome()
    assert summary.jitter_max == pytest.approx(0.002, abs=1e-9)  # |98 ms - 100 ms|
    assert summary.jitter_p50 == pytest.approx(0.001, abs=1e-9)


def test_realtime_tick_before_its_steps_time_is_ignored():
    """Step k is due at step 0's tick + k dt: a timer's catch-up tick (queued while the plant was
    held up) does not take the next step early."""
    p = policy("realtime")
    p.on_command(0, GOOD, ms(10))
    assert p.on_tick(ms(150), controller_connected=True).output.step == 1  # step 0's tick, 50 ms late
    p.on_command(1, GOOD, ms(155))
    assert p.on_tick(ms(158), controller_connected=True) is None  # a catch-up, 92 ms early
    assert p.on_tick(ms(199), controller_connected=True) is None  # 51 ms early
    assert p.on_tick(ms(201), controller_connected=True).output.step == 2  # 49 ms early: taken
    assert p.on_tick(ms(350), controller_connected=True).output.step == 3  # on time
    assert faults(p) == {"late": 1}  # step 2's command had not come at its tick
    _, summary = p.outcome()
    assert summary.jitter_max == pytest.approx(0.049, abs=1e-9)  # |(201 - 150) ms - 100 ms|


def test_invalid_settings_are_named():
    with pytest.raises(ValueError, match="stepping mode must be one of lockstep, realtime, got 'fast'"):
        policy("fast")
    with pytest.raises(ValueError, match="fallback must be one of zero, hold, got 'brake'"):
        policy(fallback="brake")


# ---------------------------------------------------------------- determinism
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_policy_driven_run_equals_the_batch_core(mode):
    """Commands always on time: the twin's stepping gives FlapSimulator.run's and simulate's numbers."""
    n = 600
    p = policy(mode, n_steps=n)
    t = 0.0
    while not p.finished:
        k = p.sim.step_index
        step = p.on_command(k, GOOD, ms(t + 1), "damper", {"damping": DAMPER.damping})
        if mode == "realtime":
            step = p.on_tick(ms(t + 100), controller_connected=True)
        assert step.command == GOOD
        t += 100.0
    sim = FlapSimulator(HYDRO, WAVE, DT)
    ref = np.vstack([sim.initial_row, sim.run(DAMPER, n)])
    rows = p.record.rows()
    assert rows.shape == ref.shape and faults(p) == {}
    assert np.all(np.abs(rows - ref) <= 1e-12 * np.abs(ref).max(axis=0))  # per column, to its scale
    result, summary = p.outcome()
    headless = simulate(HYDRO, WAVE, DAMPER, duration=n * DT, dt=DT)
    assert summary.run.power.mean_power == pytest.approx(headless.summary.power.mean_power, rel=1e-12)
    assert summary.run.max_abs_pitch == pytest.approx(headless.summary.max_abs_pitch, rel=1e-12)
    assert summary.run.pto == "damper" and summary.complete


def test_the_command_timeout_counts_from_the_first_state_not_from_construction():
    """Building the simulator can take seconds on a loaded machine (JIT): step 0 must not fall back."""
    p = policy()  # built at wall time 0
    p.begin(ms(5000.0))  # state 0 goes out 5 s later
    assert p.on_tick(ms(6000.0), True) is None and faults(p) == {}
    assert p.on_tick(ms(7100.0), True).fallback is not None


def test_the_command_timeout_counts_from_when_the_states_went_out():
    """A first run compiles the plant's step: the command came at 0 ms, the step's states went out
    at 5 s; the controller's next command is awaited from there, not from its previous one."""
    p = policy()
    p.begin(0.0)
    assert p.on_command(0, GOOD, 0.0) is not None  # the plant steps (here: seconds of JIT)
    p.sent(ms(5000.0))
    assert p.on_tick(ms(6000.0), True) is None and faults(p) == {}
    assert p.on_tick(ms(7100.0), True).fallback is not None


# ---------------------------------------------------------------- the plant's own duties
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_second_command_for_one_step_ends_the_run_refused(mode):
    """Two controllers answer the same state: the run ends there (incomplete), not raced."""
    p = policy(mode=mode)
    for k in range(5):
        p.on_command(k, GOOD, ms(100 * k))
        p.on_tick(ms(100 * k + 50), controller_connected=True)  # realtime: the step
    last = p.sim.step_index - 1
    assert p.on_command(last, ImpedanceCommand(damping=1.0), ms(9)) is None
    assert p.finished and faults(p) == {"refused": 1}
    assert "two controllers" in p.record.fault_examples["refused"][0]
    _, summary = p.outcome()
    assert not summary.complete and p.on_tick(ms(200), controller_connected=True) is None


def test_the_plant_clips_every_command_to_its_torque_limit():
    p = SteppingPolicy(HYDRO, WAVE, DT, 300, now=0.0, limits=Limits(torque_limit=1.0e5))
    torques = [p.on_command(k, ImpedanceCommand(torque_offset=(-1) ** k * 3.0e5), ms(k)).output.torque_pto
               for k in range(300)]
    assert max(abs(t) for t in torques) == pytest.approx(1.0e5, rel=1e-12)


def test_the_plant_meters_the_power_as_a_headless_run_does():
    """The plant's meter (what /power carries) ends at the headless running mean and energy."""
    p = SteppingPolicy(HYDRO, WAVE, DT, 300, now=0.0, energy_flux=2.0e4, width=HYDRO.flap_width)
    for k in range(300):
        p.on_command(k, GOOD, ms(k))
    ds = simulate(HYDRO, WAVE, DAMPER, 30.0, DT).dataset
    assert p.reading.energy == pytest.approx(float(ds.energy[-1]), rel=1e-9)
    assert p.reading.power_mean == pytest.approx(float(ds.power_mean[-1]), rel=1e-9)
    assert p.reading.capture_width == pytest.approx(p.reading.power_mean / 2.0e4, rel=1e-12)
