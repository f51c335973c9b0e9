"""Design sweeps on the Dask engine (oswec_ros.aep.sweep, .engine) and the `oswec aep` command.

Synthetic devices (closed-form hydro, no BEM) and short runs; two local clusters
(1 and 2 workers, 127.0.0.1 only) shared by the module.
"""

import dataclasses
import os
import signal
import socket
import time

import numpy as np
import pytest
import typer
import xarray as xr
from typer.testing import CliRunner

from oswec_ros.aep import AepError, AepSettings, Engine, EngineError, SeaStateRecords, run_sweep
from oswec_ros.aep.engine import SCHEDULER_ENV
from oswec_ros.frequency import intrinsic_impedance
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.site.energy import energy_flux as site_flux
from oswec_ros.waves import group_velocity

DEPTH, RHO, G = 8.2, 1025.0, 9.81
SETTINGS = AepSettings(seeds=2, duration=200.0, ramp_time=50.0, n_components=200, chunk_runs=3)
WIDTHS, DAMPINGS = [14.0, 18.0], ["opt", 1e7]


def flap_hydro(width: float):
    """A closed-form flap of ``width`` [m] (Haskind excitation grows with the width)."""
    return analytic_hydro(flap_width=width, water_depth=DEPTH, rho=RHO, g=G)


def sample_records(n: int = 240, seed: int = 7) -> SeaStateRecords:
    """Sea states in 3 <= Te < 6 s, 0 < Hm0 < 2 m; none with Hm0 >= 1 m and Te < 4 s (empty bins)."""
    rng = np.random.default_rng(seed)
    hm0 = rng.uniform(0.05, 1.95, n)
    te = rng.uniform(3.0, 5.95, n)
    te = np.where((hm0 >= 1.0) & (te < 4.0), te + 1.0, te)
    tp = te / 0.857
    return SeaStateRecords(hm0=hm0, te=te, tp=tp, energy_flux=site_flux(hm0, tp, DEPTH, rho=RHO, g=G),
                           depth=DEPTH, rho=RHO, g=G, site="Nowshahr", point_id="test")


@pytest.fixture(scope="module")
def engine1():
    with Engine(workers=1) as e:
        yield e


@pytest.fixture(scope="module")
def engine2():
    with Engine(workers=2) as e:
        yield e


@pytest.fixture(scope="module")
def reference(engine1):
    """The sweep on one worker, no store."""
    return run_sweep(sample_records(), WIDTHS, DAMPINGS, engine1, hydro_fn=flap_hydro, settings=SETTINGS)


# ------------------------------------------------------------------ physics
def constant_width_hydro(capture_width: float, damping: float):
    """A flap that absorbs ``capture_width`` [m] of every wave component's flux under ``damping``.

    Its excitation is set so that c |X|^2 / (rho g c_g |Z_i + c|^2) = capture_width
    at every frequency: the frequency-domain capture width is then the same for
    any spectrum, and the MAEP is known in closed form.
    """
    h = analytic_hydro(flap_width=18.0, water_depth=DEPTH, rho=RHO, g=G)
    cg = group_velocity(h.omega, DEPTH, G)
    x = np.sqrt(capture_width * RHO * G * cg * np.abs(intrinsic_impedance(h, h.omega) + damping) ** 2 / damping)
    return dataclasses.replace(h, excitation=x[:, None] + 0j)


def test_maep_of_a_constant_capture_width_device(engine2):
    """MAEP = L x mean J x 8766 h, exactly in the frequency domain, within the seed spread in time."""
    cw, c = 7.0, 2e7
    rec = sample_records()
    settings = AepSettings(seeds=3, duration=600.0, ramp_time=100.0, n_components=300)
    res = run_sweep(rec, [18.0], [c], engine2, hydro_fn=lambda w: constant_width_hydro(cw, c),
                    settings=settings)
    ds = res.dataset.isel(width=0, damping=0)
    expected = cw * rec.energy_flux.mean() * 8766.0 * 3600.0
    occupied = ds.record_count.values > 0
    np.testing.assert_allclose(ds.fd_capture_width.values[occupied], cw, rtol=1e-3)
    assert float(ds.maep_fd) == pytest.approx(expected, rel=1e-3)
    assert abs(float(ds.maep) - expected) < 3 * float(ds.maep_uncertainty) + 0.01 * expected
    np.testing.assert_allclose(ds.capture_width_mean.values[occupied], cw, rtol=0.05)
    assert float(ds.capture_width_ratio) == pytest.approx(cw / 18.0, rel=0.02)
    assert float(ds.maep_uncertainty) > 0


def test_sweep_dataset_and_empty_bins(reference):
    ds, stats = reference.dataset, reference.stats
    occupied = ds.record_count > 0
    n_occupied = int(occupied.sum())
    assert 0 < n_occupied < ds.record_count.size  # the sample leaves bins empty
    assert stats.n_tasks == n_occupied * SETTINGS.seeds * len(WIDTHS) * len(DAMPINGS)  # empty bins not run
    assert bool(ds.capture_width_mean.where(~occupied).isnull().all())  # NaN there, not 0
    assert int(ds.capture_width_count.where(~occupied, 0).max()) == 0
    assert int(ds.capture_width_count.where(occupied).min()) == SETTINGS.seeds
    assert (ds.wave_seed.values[~occupied.values] == -1).all() and (ds.wave_seed.values[occupied.values] >= 0).all()
    assert bool(np.isfinite(ds.maep).all()) and bool((ds.maep > 0).all())
    # the optimal damping absorbs at least as much as a fixed one in each bin (frequency domain)
    fd = ds.fd_capture_width.where(occupied)
    assert bool((fd.sel(damping="optimal") >= fd.sel(damping="1e+07") * (1 - 1e-9)).where(occupied, True).all())
    # time and frequency domain agree within the seed spread
    assert float(np.abs(ds.maep_td_fd_difference).max()) < 0.05
    assert ds.attrs["empty_bins_skipped"] == int((~occupied).sum())
    assert reference.best["maep"]["width"] in WIDTHS and reference.best["study_range"] == [18.0, 23.0]


def test_a_design_that_blows_up_in_a_sea_state_has_no_time_domain_maep(engine1):
    """11 m seas flip a lightly damped flap past 90 degrees: flagged, NaN, not averaged away, not the best."""
    hm0, te = np.array([1.2, 1.3, 11.2, 11.3]), np.full(4, 6.5)
    rec = SeaStateRecords(hm0=hm0, te=te, tp=te / 0.857, energy_flux=site_flux(hm0, te / 0.857, DEPTH, rho=RHO, g=G),
                          depth=DEPTH, rho=RHO, g=G, site="Anzali")
    ds = run_sweep(rec, [18.0], [1e6, 1e8], engine1, hydro_fn=flap_hydro, settings=SETTINGS).dataset.isel(width=0)
    weak, strong = ds.sel(damping="1e+06"), ds.sel(damping="1e+08")
    big = dict(hm0=11.25)
    assert int(weak.diverged_runs.sel(big).item()) == SETTINGS.seeds and int(weak.diverged_bins) == 1
    assert np.isnan(float(weak.capture_width_mean.sel(big).item())) and np.isnan(float(weak.maep))
    assert np.isfinite(float(weak.capture_width_mean.sel(hm0=1.25).item()))  # the calm bin still has one
    assert np.isfinite(float(weak.maep_fd))  # the linear estimate does not know the flap flipped
    assert int(strong.diverged_bins) == 0 and float(strong.maep) > 0
    assert float(strong.design_max_abs_pitch) < np.pi / 2


def test_bins_the_model_cannot_simulate_are_refused_before_any_run(engine1):
    def narrow(width):
        return analytic_hydro(flap_width=width, water_depth=DEPTH, omega=np.linspace(0.05, 1.0, 200))

    with pytest.raises(AepError, match="Te bin 3.5 s, width 14 m: only .* in the hydro band"):
        run_sweep(sample_records(), [14.0], ["opt"], engine1, hydro_fn=narrow, settings=SETTINGS)
    coarse = dataclasses.replace(SETTINGS, dt=0.25, duration=200.0)
    with pytest.raises(AepError, match="Te bin 3.5 s, width 14 m: dt = 0.25 s is too coarse"):
        run_sweep(sample_records(), [14.0], ["opt"], engine1, hydro_fn=flap_hydro, settings=coarse)


# ------------------------------------------------------------------- engine
def test_one_and_two_workers_give_the_same_bits(reference, engine2):
    two = run_sweep(sample_records(), WIDTHS, DAMPINGS, engine2, hydro_fn=flap_hydro, settings=SETTINGS)
    assert two.stats.workers == 2 and reference.stats.workers == 1
    xr.testing.assert_identical(two.dataset, reference.dataset)


def test_an_interrupted_run_resumes_from_finished_chunks(reference, engine2, tmp_path):
    class Interrupted(Exception):
        pass

    def stop_after_two_chunks(done, total):
        if done >= 2 * SETTINGS.chunk_runs:
            raise Interrupted

    kwargs = dict(hydro_fn=flap_hydro, settings=SETTINGS, store_dir=tmp_path)
    with pytest.raises(Interrupted):
        run_sweep(sample_records(), WIDTHS, DAMPINGS, engine2, on_chunk=stop_after_two_chunks, **kwargs)
    stored = len(list(tmp_path.glob("*.npz")))
    assert stored >= 2
    again = run_sweep(sample_records(), WIDTHS, DAMPINGS, engine2, **kwargs)
    assert again.stats.resumed >= 2 * SETTINGS.chunk_runs
    assert again.stats.computed == again.stats.n_tasks - again.stats.resumed > 0
    xr.testing.assert_identical(again.dataset, reference.dataset)
    # a third run computes nothing, whatever the chunking
    third = run_sweep(sample_records(), WIDTHS, DAMPINGS, engine2,
                      **{**kwargs, "settings": dataclasses.replace(SETTINGS, chunk_runs=5)})
    assert third.stats.computed == 0 and third.stats.n_chunks == 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_is_a_clear_error_within_seconds():
    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.perf_counter()
    with pytest.raises(EngineError, match=f"cannot reach the Dask scheduler at {address}"):
        with Engine(scheduler=address, connect_timeout=2.0):
            pass
    assert time.perf_counter() - t0 < 10.0
    with pytest.raises(EngineError, match="not both"):
        Engine(workers=2, scheduler=address)


def test_the_scheduler_comes_from_the_environment(engine2, monkeypatch):
    address = engine2.client.scheduler.address
    monkeypatch.setenv(SCHEDULER_ENV, address)
    with Engine() as e:
        assert e.scheduler == address and e.n_workers == 2 and "scheduler" in e.description
    assert Engine(workers=1).scheduler is None  # explicit local workers win over the variable


def test_cli_on_the_demo_hindcast(engine2, monkeypatch, tmp_path):
    """`oswec aep` end to end through an existing scheduler (from the environment), synthetic flaps."""
    import oswec_ros.aep as aep_pkg
    from oswec_ros.commands import aep as command

    def study_flap_hydro(records, **kwargs):  # a band to 4 rad/s, like the BEM's
        return lambda w: analytic_hydro(flap_width=w, water_depth=records.depth, rho=records.rho, g=records.g,
                                        omega=np.linspace(0.05, 4.0, 400))

    monkeypatch.setattr(aep_pkg, "study_flap_hydro", study_flap_hydro)
    monkeypatch.setenv(SCHEDULER_ENV, engine2.client.scheduler.address)
    app = typer.Typer()
    command.register(app)
    args = ["--site", "Amirabad", "--widths", "14,22", "--dampings", "opt", "--seeds", "1", "--duration", "150",
            "--ramp", "50", "--out", str(tmp_path), "--no-progress"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "SYNTHETIC" in result.output and "best MAEP" in result.output and "18-23 m" in result.output
    for name in ("aep.nc", "designs.csv", "bins.csv", "occurrence.csv", "capture_width.csv", "mean_power.csv",
                 "occurrence.png", "capture_width.png", "power.png", "maep.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    with xr.open_dataset(tmp_path / "aep.nc") as ds:
        assert ds.sizes["width"] == 2 and ds.attrs["site"] == "Amirabad" and ds.maep.attrs["units"] == "J"
        assert [k for k, v in ds.variables.items() if "units" not in v.attrs] == []
    assert len((tmp_path / "designs.csv").read_text().splitlines()) == 3
    again = CliRunner().invoke(app, args)  # everything resumes
    assert again.exit_code == 0 and "0 runs in 0 chunks" in again.output


@pytest.mark.parametrize("extra, message", [(["--workers", "1", "--scheduler", "tcp://127.0.0.1:1"], "not both"),
                                            (["--hm0-bin", "0.8"], "Hm0 bin width"),
                                            (["--dampings", "opt,fast"], "neither a number"),
                                            (["--site", "Baku"], "unknown site")])
def test_cli_bad_input(extra, message, tmp_path):
    from oswec_ros.commands import aep as command

    app = typer.Typer()
    command.register(app)
    result = CliRunner().invoke(app, ["--site", "Nowshahr", "--out", str(tmp_path), "--no-progress", *extra])
    assert result.exit_code == 2 and message in result.output, result.output


def test_a_killed_worker_has_its_tasks_retried(reference, engine2):
    """SIGKILL one of the two workers after the first chunk: Dask reruns its tasks, the result is complete."""
    pids = list(engine2.client.run(os.getpid).values())
    killed = []

    def kill_one(done, total):
        if not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    res = run_sweep(sample_records(), WIDTHS, DAMPINGS, engine2, hydro_fn=flap_hydro,
                    settings=dataclasses.replace(SETTINGS, chunk_runs=1),
                    on_chunk=kill_one)
    assert killed
    xr.testing.assert_equal(res.dataset, reference.dataset)  # values; the attributes hold chunk_runs
    engine2.client.wait_for_workers(2, timeout=30)  # the nanny restarted it
    assert pids[0] not in engine2.client.run(os.getpid).values()


def test_a_process_computes_a_sea_states_figures_once_and_keys_them_by_all_they_depend_on(monkeypatch):
    """process_sea_figures = sea_figures; computed once per (model digest, Hm0, Tp, damping, settings),
    a NaN damping (the optimum) matching itself; another model, damping or settings computes anew."""
    from oswec_ros.aep import runs

    calls = []
    real = runs.sea_figures
    monkeypatch.setattr(runs, "sea_figures", lambda *a: calls.append(a) or real(*a))
    runs.forget_sea_figures()
    models = [runs.design_model(flap_hydro(w), SETTINGS.dt) for w in (14.0, 18.0)]
    first = runs.process_sea_figures(models[0], 1.0, 6.0, np.nan, SETTINGS)
    assert first == real(models[0], 1.0, 6.0, np.nan, SETTINGS)
    assert runs.process_sea_figures(models[0], 1.0, 6.0, np.nan, SETTINGS) is first and len(calls) == 1
    for args in ((models[1], 1.0, 6.0, np.nan, SETTINGS), (models[0], 1.0, 6.0, 1e7, SETTINGS),
                 (models[0], 1.0, 6.0, np.nan, dataclasses.replace(SETTINGS, n_components=100))):
        assert runs.process_sea_figures(*args) == real(*args)
    assert len(calls) == 4
    runs.forget_sea_figures()
