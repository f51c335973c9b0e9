"""Arrays of flaps: layout files, multi-body BEM, the N-flap time domain, interaction factor, array AEP.

Physics references: reciprocity of the radiation coefficients, the Haskind-Newman relation per
flap (and for the cross damping), the discrete energy balance of the coupled scheme, the
coupled frequency domain, a multi-body Capytaine run set up by hand (separate bodies joined by
capytaine's own Multibody), the single flap (N = 1: bit for bit in the step API and on given
excitation series, 1e-12 in a batch run on a wave), and two flaps far apart
(q -> 1, couplings decay). Coarse meshes (1.5 m panels, a few frequencies) keep this under a
minute or so; the shipped 3-flap rows are checked without BEM.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from dataclasses import astuple
from pathlib import Path

import numpy as np
import pytest

from oswec_ros.array.interaction import array_mean_power, array_response, interaction_factor
from oswec_ros.array.layout import FlapArray, load_array, row_positions, single_flap_array
from oswec_ros.array.run import simulate_array
from oswec_ros.config import CONFIG_DIR, ConfigError, load_device
from oswec_ros.dynamics import OUTPUT_FIELDS, ExcitationSeries, FlapSimulator
from oswec_ros.dynamics.array_simulator import ArraySimulator
from oswec_ros.dynamics.excitation import excitation_source
from oswec_ros.dynamics.plant import Plant
from oswec_ros.hydro import get_hydro
from oswec_ros.hydro.adapter import array_from_dataset
from oswec_ros.hydro.bem import dof_name, run_array_bem
from oswec_ros.hydro.coefficients import ArrayHydro
from oswec_ros.hydro.database import get_array_hydro, with_array_attrs
from oswec_ros.frequency import passive_mean_power
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.waves import group_velocity, irregular_wave, regular_wave

DEVICES = CONFIG_DIR / "devices"
ARRAYS = DEVICES / "arrays"
T8 = 2 * math.pi / 8
COL = {name: i for i, name in enumerate(OUTPUT_FIELDS)}


def coarse(name="wecsim_oswec.yaml", **hydro):
    dev = load_device(DEVICES / name)
    settings = {"panel_size": 1.5, "n_omega": 12, "omega_min": 0.3, "omega_max": 3.6, **hydro}
    return dev.model_copy(update={"hydro": dev.hydro.model_copy(update=settings)})


def bem(arr, **options):
    """(ArrayHydro, dataset) of a hinge-only array BEM, without the cache."""
    ds, hst, _ = run_array_bem(arr, radiating="hinge", **options)
    return array_from_dataset(with_array_attrs(ds, arr, hst)), ds


def row(device, count, gap, name="row"):
    return FlapArray(name, device, row_positions(device, count, gap), (device.pto,) * count)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """Two WEC-Sim flaps 2 m apart (1.5 m panels, 12 frequencies), through the cache."""
    cache = tmp_path_factory.mktemp("array_cache")
    arr = row(coarse(), 2, 2.0, "pair")
    return arr, get_array_hydro(arr, cache_dir=cache), cache


# ------------------------------------------------------------------ layout files
@pytest.mark.parametrize("path", sorted(ARRAYS.glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_array_files(path):
    """Every shipped array is a 3-flap transverse row of a shipped single-flap device, bases apart."""
    arr = load_array(path)
    assert arr.n_flaps == 3 and np.all(arr.positions[:, 0] == 0)
    spacing = np.diff(arr.positions[:, 1])
    assert np.all(spacing >= max(arr.device.flap.width, arr.device.base.width))
    assert (DEVICES / f"{arr.device.name}.yaml").is_file()


def test_array_file_errors(tmp_path):
    dev = DEVICES / "wecsim_oswec.yaml"
    cases = {"row:\n  count: 2\n  gap: 0.0\n": "overlap",          # bases 18.04 m wide, flaps 18 m
             "row:\n  count: 6\n  gap: 5.0\n": "row.count",
             "flaps:\n  - {x: 0, y: 0}\n  - {x: 1.0, y: 5.0}\n": "overlap",
             "": "exactly one layout"}
    for body, expected in cases.items():
        path = tmp_path / "a.yaml"
        path.write_text(f"name: a\ndevice: {dev}\n{body}")
        with pytest.raises(ConfigError, match=expected):
            load_array(path)
    path.write_text("name: a\ndevice: nowhere.yaml\nrow: {count: 2, gap: 4}\n")
    with pytest.raises(ConfigError, match="device: no such device file"):
        load_array(path)


def test_xy_layout_and_per_flap_pto(tmp_path):
    path = tmp_path / "xy.yaml"
    path.write_text(f"name: xy\ndevice: {DEVICES / 'wecsim_oswec.yaml'}\nhydro: {{panel_size: 1.0}}\n"
                    "flaps:\n  - {x: 0, y: -15}\n  - {x: 30, y: 15, pto: {kind: damper, damping: 2.0e7}}\n")
    arr = load_array(path)
    assert arr.positions.tolist() == [[0.0, -15.0], [30.0, 15.0]]
    assert arr.ptos[0].damping == 12000.0 and arr.ptos[1].damping == 2.0e7
    assert arr.device.hydro.panel_size == 1.0 and arr.device.hydro.n_omega == 60


# ------------------------------------------------------------------ multi-body BEM
def test_reciprocity(pair):
    """A_ij = A_ji, B_ij = B_ji (and A_inf, surge-from-pitch aside) to BEM precision (float32 Green function)."""
    _, h, _ = pair
    for m in (h.added_mass, h.radiation_damping, h.added_mass_inf[None]):
        scale = np.max(np.abs(m))
        assert np.max(np.abs(m - np.swapaxes(m, 1, 2))) < 1e-5 * scale
    # the row is symmetric about y = 0: both flaps see the same diagonal terms and |X|
    assert h.added_mass[:, 0, 0] == pytest.approx(h.added_mass[:, 1, 1], rel=1e-5)
    np.testing.assert_allclose(np.abs(h.excitation[..., 0]), np.abs(h.excitation[..., 1]), rtol=1e-5)
    assert np.max(h.coupling() - np.eye(2)) > 0.2  # close flaps: strong radiation coupling


def test_haskind_per_flap():
    """B_ij = k / (8 pi rho g c_g) Re int X_i conj(X_j) dbeta over all headings (Haskind-Newman), for
    each flap and the cross term; the row is symmetric about x = 0, so 2 x the integral over
    [-pi/2, pi/2] (Simpson, 13 headings). Coarse mesh: within 3 % of the largest B."""
    from scipy.integrate import simpson

    dev = coarse()
    arr = row(dev, 2, 2.0)
    betas = np.linspace(-np.pi / 2, np.pi / 2, 13)
    omega = np.array([T8, 1.2])
    h, ds = bem(arr, omega=omega, wave_directions=betas)
    k = np.asarray(ds.wavenumber.sel(omega=omega).values)
    cg = group_velocity(omega, dev.water_depth, dev.hydro.g)
    x = h.excitation  # (w, beta, flap)
    integral = 2 * simpson(np.einsum("wbi,wbj->wbij", x, np.conj(x)).real, x=betas, axis=1)
    b_haskind = (k / (8 * np.pi * dev.hydro.rho * dev.hydro.g * cg))[:, None, None] * integral
    scale = np.max(np.abs(h.radiation_damping), axis=(1, 2))[:, None, None]
    assert np.max(np.abs(b_haskind - h.radiation_damping) / scale) < 0.03


def test_two_flaps_against_hand_built_capytaine():
    """The array body (joined hulls, dofs on each flap's faces) against capytaine's own Multibody of
    four separate bodies (two flaps with a hinge dof each, two fixed bases) built here from
    ``mesh_parallelepiped``: Anzali's flap (0.2 m over its base), 1.5 m panels, no lid, a 3 m gap.
    Same panels, so the tolerance is the solver's: 1e-4 of the largest value."""
    import capytaine as cpt
    from capytaine.bodies.dofs import RotationDof

    dev = coarse("anzali.yaml", lid=False)
    arr = row(dev, 2, 3.0)
    omega = [0.6, 1.5]
    mine, _ = bem(arr, omega=omega)

    ps, f, b, depth = dev.hydro.panel_size, dev.flap, dev.base, dev.water_depth
    z_bottom = -depth + b.height + f.base_gap

    def res(sx, sy, sz):
        even = lambda n: n + n % 2  # noqa: E731
        return even(math.ceil(sx / ps - 1e-9)), even(math.ceil(sy / ps - 1e-9)), math.ceil(sz / ps - 1e-9)

    bodies = []
    for i, (x, y) in enumerate(arr.positions):
        flap = cpt.mesh_parallelepiped(size=(f.thickness, f.width, -z_bottom), center=(x, y, 0.5 * z_bottom),
                                       resolution=res(f.thickness, f.width, -z_bottom), missing_sides={"top"})
        base = cpt.mesh_parallelepiped(size=(b.length, b.width, b.height), center=(x, y, -depth + 0.5 * b.height),
                                       resolution=res(b.length, b.width, b.height), missing_sides={"bottom"})
        hinge = RotationDof(rotation_center=(x, y, dev.hinge_z), direction=(0, 1, 0))
        bodies += [cpt.FloatingBody(mesh=flap, dofs={"pitch": hinge}, name=f"flap{i}"),
                   cpt.FloatingBody(mesh=base, dofs={}, name=f"base{i}")]
    body = bodies[0] + bodies[1] + bodies[2] + bodies[3]
    solver = cpt.BEMSolver()
    common = dict(water_depth=depth, rho=dev.hydro.rho, g=dev.hydro.g)
    for k, w in enumerate(omega):
        for j in range(2):
            r = solver.solve(cpt.RadiationProblem(body=body, radiating_dof=f"flap{j}__pitch", omega=w, **common),
                             keep_details=False)
            for i in range(2):
                scale_a, scale_b = np.max(np.abs(mine.added_mass[k])), np.max(np.abs(mine.radiation_damping[k]))
                assert abs(r.added_mass[f"flap{i}__pitch"] - mine.added_mass[k, i, j]) < 1e-4 * scale_a
                assert abs(r.radiation_damping[f"flap{i}__pitch"] - mine.radiation_damping[k, i, j]) < 1e-4 * scale_b
        d = solver.solve(cpt.DiffractionProblem(body=body, wave_direction=0.0, omega=w, **common), keep_details=False)
        fk = cpt.assemble_dataset([d]).Froude_Krylov_force.sel(omega=w, wave_direction=0.0)
        for i in range(2):
            x = np.conj(d.forces[f"flap{i}__pitch"] + complex(fk.sel(influenced_dof=f"flap{i}__pitch")))
            assert abs(x - mine.excitation[k, 0, i]) < 1e-4 * np.max(np.abs(mine.excitation[k]))


def test_database_files(pair):
    """Cache hit, the /array group read back, BEMIO body-to-body shapes (flap i = body 2i-1, base = 2i)."""
    from oswec_ros.hydro.bemio import read_bemio_h5

    arr, h, cache = pair
    again = get_array_hydro(arr, cache_dir=cache)
    assert again.meta["cache_hit"] is True and h.meta["cache_hit"] is False
    np.testing.assert_array_equal(again.radiation_damping, h.radiation_damping)
    np.testing.assert_array_equal(again.excitation, h.excitation)
    b = read_bemio_h5(h.meta["path"])
    nw = len(h.omega)
    assert b["body1"]["hydro_coeffs"]["added_mass"]["all"].shape == (6, 24, nw)
    assert b["body3"]["properties"]["cg"].tolist() == [0.0, 10.0, -3.9]  # 18 m flap + 2 m gap
    assert b["body2"]["properties"]["name"] == "base" and not np.any(b["body2"]["hydro_coeffs"]["added_mass"]["all"])
    rho, w = b["simulation_parameters"]["rho"], b["simulation_parameters"]["w"]
    # surge-surge damping of flap 1 from flap 2 (body 3, dof 1 -> column 12) is BEMIO-normalised
    b13 = b["body1"]["hydro_coeffs"]["radiation_damping"]["all"][0, 12] * rho * w
    assert np.max(np.abs(b13)) > 0
    import xarray as xr

    with xr.open_dataset(h.meta["netcdf_path"]) as ds:
        assert dof_name(1, "Hinge_pitch") in [str(v) for v in ds.radiating_dof.values]


def test_single_flap_array_is_the_single_database():
    dev = load_device(DEVICES / "wecsim_oswec.yaml")
    single = get_hydro(dev)
    ah = get_array_hydro(single_flap_array(dev))
    assert ah.n_flaps == 1
    np.testing.assert_array_equal(ah.flap(0).radiation_damping, single.radiation_damping)
    np.testing.assert_array_equal(ah.flap(0).excitation, single.excitation)


# ------------------------------------------------------------------ time domain
@pytest.fixture(scope="module")
def wecsim():
    return get_hydro(load_device(DEVICES / "wecsim_oswec.yaml"))


def same_to_roundoff(actual, desired, err_msg=""):
    """Equal to 1e-12 of each column's largest value. A batch run of one flap in the array differs
    from the single flap's only by its excitation: the single flap synthesises a run's excitation in
    one piece, the array in blocks of CHUNK steps (so that its step API and batch run are the same
    bits), and the chirp-z sums of other blocks round differently (measured 5e-14 of the excitation,
    1.3e-13 of the rows after 3000 steps)."""
    actual, desired = np.atleast_2d(np.asarray(actual, float)), np.atleast_2d(np.asarray(desired, float))
    if actual.shape[0] == 1:
        actual, desired = actual.T, desired.T
    scale = np.maximum(np.max(np.abs(desired), axis=0), 1e-300)
    np.testing.assert_array_less(np.max(np.abs(actual - desired), axis=0), 1e-12 * scale + 1e-300, err_msg=err_msg)


@pytest.mark.parametrize("pto", [ImpedanceCommand(damping=1.2e7), ImpedanceCommand(damping=3e7, torque_limit=2.0e6)], ids=["damper", "limit"])
def test_one_flap_is_the_single_flap_to_roundoff(wecsim, pto):
    wave = irregular_wave(2.5, 8.0, seed=1, water_depth=wecsim.water_depth, ramp_time=50.0)
    single = FlapSimulator(wecsim, wave, 0.1)
    rows = np.vstack([single.initial_row, single.run(pto, 2500)])
    arr = ArraySimulator(ArrayHydro.from_hinge(wecsim), wave, 0.1)
    rows_arr = np.vstack([arr.initial_rows[0], arr.run([pto], 2500)[:, 0]])
    same_to_roundoff(rows_arr, rows)


def test_one_flap_step_api_with_drag_is_the_single_flap(wecsim):
    """The step API synthesises the excitation in the same chunks for both: the same bits."""
    wave = regular_wave(2.0, 8.0, ramp_time=20.0, water_depth=wecsim.water_depth)
    single = FlapSimulator(wecsim, wave, 0.1, drag=2e6, pitch_rate0=0.02, pitch0=0.01)
    arr = ArraySimulator(ArrayHydro.from_hinge(wecsim), wave, 0.1, drag=2e6, pitch_rate0=0.02, pitch0=0.01)
    assert tuple(single.initial_row) == tuple(arr.initial_rows[0])
    a, b = [], []
    for k in range(400):
        cmd = ImpedanceCommand(damping=1e7, stiffness=-1e6 * (k % 3), torque_limit=1.5e6)
        a.append(astuple(single.step(cmd)))
        b.append(astuple(arr.step([cmd])[0]))
    np.testing.assert_array_equal(b, a)
    assert astuple(arr.state[0]) == astuple(single.state)


@pytest.fixture(scope="module")
def shipped_wecsim():
    """The shipped WEC-Sim flap's database (an empty cache folder: never a user's BEM re-run of it)."""
    return get_hydro(load_device(DEVICES / "wecsim_oswec.yaml"), cache_dir=Path(tempfile.mkdtemp()))


def test_one_flap_plant_is_the_fast_path(shipped_wecsim):
    """The N = 1 path of the array plant (the array's kernel, which takes the single flap's step on
    its ring of rates) against the single-flap fast path, same wave, same damper: the step API and a
    batch run on the wave's excitation series bit for bit. A batch run on the WaveField itself to
    1e-12 (:func:`same_to_roundoff`: the excitation is synthesised in other blocks)."""
    h, n, damper = shipped_wecsim, 3000, ImpedanceCommand(damping=1.2e7)
    wave = irregular_wave(2.5, 8.0, seed=1, water_depth=h.water_depth, ramp_time=50.0)
    one = ArrayHydro.from_hinge(h)

    def steps(plant):
        return np.array([[astuple(o) for o in plant.step([damper])] for _ in range(700)])

    np.testing.assert_array_equal(steps(Plant(one, wave, 0.1)), steps(Plant(h, wave, 0.1)))
    pitch, surge = excitation_source(h, wave, 0.1).series(0, n + 1)
    series = ExcitationSeries(0.1, pitch, surge, np.zeros_like(pitch))
    np.testing.assert_array_equal(Plant(one, [series], 0.1).run([damper], n), Plant(h, series, 0.1).run([damper], n))
    rows, rows_one = Plant(h, wave, 0.1).run([damper], n), Plant(one, wave, 0.1).run([damper], n)
    assert not np.array_equal(rows_one, rows)  # else this test's reason is gone: make it bit for bit
    same_to_roundoff(rows_one[:, 0], rows[:, 0])


def test_one_flap_simulate_equals_chain(wecsim):
    from oswec_ros.chain import simulate

    wave = irregular_wave(2.0, 9.0, seed=4, water_depth=wecsim.water_depth, ramp_time=40.0)
    ref = simulate(wecsim, wave, ImpedanceCommand(damping=1e7), 300.0, 0.1)
    res = simulate_array(ArrayHydro.from_hinge(wecsim), wave, [ImpedanceCommand(damping=1e7)], 300.0, 0.1)
    flap = res.dataset.sel(flap=1)
    for name in ref.dataset.data_vars:
        same_to_roundoff(flap[name].values, ref.dataset[name].values, err_msg=name)
    assert res.flaps[0].summary.power.mean_power == pytest.approx(ref.summary.power.mean_power, rel=1e-12)
    assert res.interaction_factor(ref.summary.power.mean_power) == pytest.approx(1.0, rel=1e-12)


def test_energy_balance_of_the_array(pair):
    """Sum over the flaps: excitation work = PTO energy + radiated energy + change of 1/2 v'Mv + 1/2 C theta^2,
    with one damper per flap (different dampings, one torque-limited) in an irregular sea."""
    _, h, _ = pair
    wave = irregular_wave(2.0, 8.0, seed=2, n_components=150, water_depth=h.water_depth, ramp_time=40.0,
                          omega_max=3.5)
    ptos = [ImpedanceCommand(damping=8e6), ImpedanceCommand(damping=2e7, torque_limit=1.5e6)]
    sim = ArraySimulator(h, wave, 0.1)
    rows = np.concatenate([sim.initial_rows[None], sim.run(ptos, 3000)])
    t = rows[:, 0, 0]
    v, th = rows[:, :, COL["pitch_rate"]], rows[:, :, COL["pitch"]]

    def work(name):
        return float(np.sum(np.trapezoid(rows[:, :, COL[name]] * v, t, axis=0)))

    mass = h.added_mass_inf + np.diag(h.inertia_hinge)

    def stored(k):
        return 0.5 * v[k] @ mass @ v[k] + 0.5 * np.sum(h.hydrostatic_stiffness * th[k] ** 2)

    absorbed = float(np.sum(np.trapezoid(rows[:, :, COL["power"]], t, axis=0)))
    radiated = -work("torque_radiation")
    assert radiated > 0 and absorbed > 0 and np.max(np.abs(rows[:, 1, COL["torque_pto"]])) == pytest.approx(1.5e6)
    assert work("torque_excitation") == pytest.approx(absorbed + radiated + stored(-1) - stored(0), rel=1e-3)
    # and each flap's torques add up to its own inertia times its acceleration
    np.testing.assert_allclose(rows[:, :, COL["torque_total"]], h.inertia_hinge * rows[:, :, COL["pitch_acc"]],
                               rtol=1e-9, atol=1e-6 * np.max(np.abs(rows[:, :, COL["torque_total"]])))


def test_coupled_time_domain_matches_frequency_domain(pair):
    """Steady regular wave (T = 8 s, dt = 0.05 s): each flap's pitch amplitude and phase as the coupled
    frequency domain with the same hydrodynamics, i.e. A_ij(w) and B_ij(w) of the simulator's own
    kernels (the Ogilvie round trip), within 0.1 %. (Against the raw BEM values the coarse
    12-frequency grid alone costs ~3 %: the cross terms oscillate in w.)"""
    from oswec_ros.hydro.irf import ogilvie_added_mass, ogilvie_damping

    _, h, _ = pair
    wave = regular_wave(1.0, 8.0, ramp_time=30.0, water_depth=h.water_depth)
    w, c = wave.omega, np.array([5e6, 2e7])
    sim = ArraySimulator(h, wave, 0.05)
    t = sim.kernel.dt * np.arange(sim.kernel.pitch.shape[0])
    a = np.array([[ogilvie_added_mass(t, sim.kernel.pitch[:, i, j], w, h.added_mass_inf[i, j]) for j in range(2)]
                  for i in range(2)]).transpose(2, 0, 1)
    b = np.array([[ogilvie_damping(t, sim.kernel.pitch[:, i, j], w) for j in range(2)] for i in range(2)]).transpose(2, 0, 1)
    same = dataclasses.replace(h, omega=w[0] * np.array([0.999, 1.0, 1.001]), added_mass=np.repeat(a, 3, 0),
                               radiation_damping=np.repeat(b, 3, 0), excitation=np.repeat(h.excitation_at(w)[:, None], 3, 0))
    rows = sim.run([ImpedanceCommand(damping=ci) for ci in c], 6000)
    rao = array_response(same, w, damping=c)[0] * wave.amplitude[0] * np.exp(1j * wave.phase[0])
    time = rows[:, 0, 0]
    late = time > 200.0
    basis = np.column_stack([np.cos(w[0] * time[late]), -np.sin(w[0] * time[late])])
    for i in range(2):
        fit = np.linalg.lstsq(basis, rows[late, i, COL["pitch"]], rcond=None)[0]
        assert complex(*fit) == pytest.approx(rao[i], rel=1e-3)
    # the coupling matters here: each flap alone (its diagonal terms only) responds otherwise by > 5 %
    alone = [array_response(ArrayHydro.from_hinge(same.flap(i)), w, damping=c[i])[0, 0] * wave.amplitude[0]
             for i in range(2)]
    assert max(abs(abs(alone[i]) / abs(rao[i]) - 1) for i in range(2)) > 0.05


# ------------------------------------------------------------------ interaction factor
def test_q_of_one_flap_is_one(wecsim):
    wave = irregular_wave(2.0, 8.0, water_depth=wecsim.water_depth)
    r = interaction_factor(ArrayHydro.from_hinge(wecsim), wecsim, wave)
    assert r.q == pytest.approx(1.0, rel=1e-12)
    assert r.power[0] == pytest.approx(passive_mean_power(wecsim, wave, r.damping[0]), rel=1e-12)
    assert array_mean_power(ArrayHydro.from_hinge(wecsim), wave, r.damping)[0] > 0


def test_two_flaps_far_apart():
    """Regular waves, T = 8 s (wavelength ~ 70 m in 10.9 m of water): q of a two-flap row oscillates about 1
    as the gap grows from 20 to 145 m, ever closer to it, and the radiation coupling |B_12 + i w A_12| / B_11
    (the far field's envelope: B_12 alone swings through zero) decays."""
    dev = coarse(panel_size=1.8)
    gaps = np.arange(20.0, 150.0, 25.0)
    one = FlapArray("one", dev, np.zeros((1, 2)), (dev.pto,))
    wave = regular_wave(1.0, 8.0, water_depth=dev.water_depth)

    isolated = bem(one, omega=[T8])[0].flap(0)
    q, coupling = [], []
    for gap in gaps:
        h = bem(row(dev, 2, gap), omega=[T8])[0]
        q.append(interaction_factor(h, isolated, wave).q)
        coupling.append(abs(h.radiation_damping[0, 0, 1] + 1j * T8 * h.added_mass[0, 0, 1]) / h.radiation_damping[0, 0, 0])
    dq = np.array(q) - 1
    assert np.count_nonzero(np.diff(np.sign(dq))) >= 2, dq  # oscillates about 1
    assert abs(np.mean(dq)) < 0.5 * np.max(np.abs(dq)), dq
    assert np.max(np.abs(dq[-3:])) < np.max(np.abs(dq[:3])), dq  # and settles
    assert np.all(np.diff(coupling) < 0) and coupling[-1] < 0.6 * coupling[0], coupling


def test_each_flap_its_own_controller(pair):
    """One Controller instance per flap through ControllerPto (asked every step, each with its own flap's
    observation): the same numbers as the compiled batch run of the same dampers; instances stay apart."""
    from oswec_ros.control.adapter import ControllerPto, plant_description
    from oswec_ros.control.base import Controller

    class AskedDamper(Controller):  # no fixed command: the plant asks it every step
        name = "asked_damper"

        def __init__(self, damping):
            super().__init__()
            self.damping = damping

        def command(self, obs):
            return ImpedanceCommand(damping=self.damping)

    _, h, _ = pair
    wave = irregular_wave(1.5, 8.0, seed=5, n_components=100, water_depth=h.water_depth, ramp_time=30.0,
                          omega_max=3.5)
    dampings = (6e6, 1.5e7)
    ptos = [ControllerPto(AskedDamper(c), plant_description(h.flap(i), 0.1)) for i, c in enumerate(dampings)]
    rows = ArraySimulator(h, wave, 0.1).run(ptos, 600)
    np.testing.assert_array_equal(rows, ArraySimulator(h, wave, 0.1).run([ImpedanceCommand(damping=c) for c in dampings], 600))
    assert [len(p.step_times) for p in ptos] == [600, 600] and ptos[0].controller is not ptos[1].controller


def test_step_api_rejects_a_wrong_command_list(pair):
    _, h, _ = pair
    sim = ArraySimulator(h, None, 0.1)
    with pytest.raises(ValueError, match="2 flaps"):
        sim.step([ImpedanceCommand()])
    with pytest.raises(TypeError, match="ImpedanceCommand per flap"):
        sim.step([ImpedanceCommand(), 3.0])
    out = sim.step([ImpedanceCommand(), ImpedanceCommand(damping=1e6)])
    assert len(out) == 2 and out[0].step == 1 and out[1].pitch == 0.0  # still water stays still


def test_divergence_names_the_flap(pair):
    from oswec_ros.dynamics import DivergenceError

    _, h, _ = pair
    sim = ArraySimulator(h, regular_wave(1.0, 8.0, ramp_time=0.0, water_depth=h.water_depth), 0.1)
    unstable = ImpedanceCommand(stiffness=-2.0 * h.hydrostatic_stiffness[1])
    with pytest.raises(DivergenceError, match="flap 2"):
        for _ in range(4000):
            sim.step([ImpedanceCommand(damping=1e7), unstable])


def test_array_power_matrices(pair):
    """Per bin: q of the pair, each flap's power = capture width x J, the MAEPs add up."""
    from oswec_ros.aep import SeaStateRecords
    from oswec_ros.array.aep import array_power_matrices

    arr, h, cache = pair
    isolated = get_hydro(arr.device, cache_dir=cache)
    rng = np.random.default_rng(0)
    hm0, te = rng.uniform(0.5, 2.0, 200), rng.uniform(5.0, 9.0, 200)
    records = SeaStateRecords(hm0=hm0, te=te, tp=te / 0.86, energy_flux=0.49 * hm0 ** 2 * te * 1e3, depth=10.9,
                              rho=1000.0, g=9.81, site="Test")
    ds = array_power_matrices(records, h, isolated)
    occupied = ds.record_count > 0
    assert bool(np.isfinite(ds.q.where(occupied)).sum() == occupied.sum())
    assert float(ds.maep_array) == pytest.approx(float(ds.maep.sum()))
    assert float(ds.q_annual) == pytest.approx(float(ds.maep_array / ds.maep_isolated))
    assert 0.5 < float(ds.q_annual) < 1.5 and float(ds.maep_array) > 0
    np.testing.assert_allclose(ds.mean_power.sum("flap", skipna=False).values, ds.array_mean_power.values,
                               equal_nan=True)


def test_cli_array_simulate_and_errors(pair, tmp_path):
    """``oswec array simulate`` on a file of the pair's layout (its database from the fixture's cache)."""
    import json

    from typer.testing import CliRunner

    from oswec_ros.cli import app

    arr, _, cache = pair
    h = arr.device.hydro
    path = tmp_path / "pair.yaml"
    path.write_text(f"name: pair\ndevice: {DEVICES / 'wecsim_oswec.yaml'}\nrow: {{count: 2, gap: 2.0}}\n"
                    f"hydro: {{panel_size: {h.panel_size}, n_omega: {h.n_omega}, omega_min: {h.omega_min}, "
                    f"omega_max: {h.omega_max}}}\n")
    out = tmp_path / "run.json"
    r = CliRunner().invoke(app, ["array", "simulate", "--array", str(path), "--wave", "regular", "--height", "1",
                                 "--period", "8", "--duration", "100", "--ramp", "30", "--cache-dir", str(cache),
                                 "--no-progress", "--json", str(out)])
    assert r.exit_code == 0, r.output
    summary = json.loads(out.read_text())
    assert summary["n_flaps"] == 2 and 0.3 < summary["q"] < 2.0 and "q = P_array" in r.output
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"name: bad\ndevice: {DEVICES / 'wecsim_oswec.yaml'}\nrow: {{count: 2, gap: -1}}\n")
    r = CliRunner().invoke(app, ["array", "hydro", "--array", str(bad), "--no-progress"])
    assert r.exit_code == 2 and "row.gap" in r.output
