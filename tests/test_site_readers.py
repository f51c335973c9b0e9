"""Hindcast readers on the real MHKiT sample files, and their errors on bad files."""

import shutil

import numpy as np
import pandas as pd
import pytest

from oswec_ros.site import COLUMNS, HindcastError, guess_format, iter_hindcast, read_hindcast


@pytest.fixture(scope="module")
def wave_dir(shared_data):
    d = shared_data / "mhkit_wave"
    if not d.is_dir():
        pytest.skip(f"{d} is absent")
    return d


def _data_lines(path, comment):
    return [l.split() for l in path.read_text().splitlines() if l.strip() and not l.startswith(comment)]


def test_swan_table(wave_dir):
    path = wave_dir / "SWANOUT.DAT"
    rows = _data_lines(path, "%")
    df = read_hindcast(path, "swan")
    assert list(df.columns) == COLUMNS and len(df) == len(rows) == 10201
    first, last = df.iloc[0], df.iloc[-1]
    assert (first.x, first.y, first.hs, first.direction, first.tp) == (0.0, 0.0, 1.00106, 0.0, 9.5726)
    assert (last.x, last.y, last.hs, last.direction) == (1000.0, 1000.0, 1.00079, 359.981)
    assert df[["hs", "tp", "direction"]].notna().all().all()
    assert df["lon"].isna().all()  # cartesian run: [m] coordinates are not lon/lat
    assert df["point_id"].nunique() == 101 * 101
    np.testing.assert_allclose(df["hs"], [float(r[2]) for r in rows])


def test_swan_chunks_are_bounded_and_equivalent(wave_dir):
    path = wave_dir / "SWANOUT.DAT"
    chunks = list(iter_hindcast(path, "swan", chunk_size=1000))
    assert len(chunks) == 11 and max(len(c) for c in chunks) == 1000
    joined = pd.concat(chunks, ignore_index=True)
    whole = read_hindcast(path, "swan")
    np.testing.assert_array_equal(joined["hs"], whole["hs"])


def test_ndbc_stdmet_with_missing_values(wave_dir):
    path = wave_dir / "46097.txt"
    rows = _data_lines(path, "#")
    df = read_hindcast(path, "ndbc", lon=-124.0, lat=44.6, depth=100.0)
    assert len(df) == len(rows) == 6490
    wvht = [r[8] for r in rows]
    assert df["hs"].notna().sum() == sum(v != "MM" for v in wvht) == 2164
    assert df["tp"].notna().sum() == sum(r[9] != "MM" for r in rows)
    assert df["time"].iloc[0] == pd.Timestamp("2019-04-02 13:50")
    assert df["time"].iloc[-1] == pd.Timestamp("2019-02-16 00:00")
    assert np.isnan(df["hs"].iloc[0]) and df["hs"].iloc[3] == 1.5 and df["tp"].iloc[4] == 15.0
    assert df["hs"].iloc[-2] == 5.6 and df["point_id"].iloc[0] == "46097"
    assert (df["lon"] == -124.0).all() and (df["depth"] == 100.0).all()


def test_wpto_csv_with_meta(wave_dir):
    path = wave_dir / "single_year_hindcast_multiparam.csv"
    raw = pd.read_csv(path)
    df = read_hindcast(path, "wpto")
    assert len(df) == len(raw) == 8748
    assert df["time"].iloc[0] == pd.Timestamp("1995-01-01 01:00")
    assert df["time"].iloc[-1] == pd.Timestamp("1995-12-31 23:00")
    assert df["hs"].iloc[0] == pytest.approx(2.4843662) and df["tp"].iloc[0] == pytest.approx(14.662757)
    assert df["hs"].iloc[-1] == pytest.approx(4.8745213) and df["direction"].iloc[-1] == pytest.approx(349.80212)
    assert (df["lat"] == 44.567).all() and (df["lon"] == -124.229).all() and (df["depth"] == 67.7445).all()
    assert df["point_id"].iloc[0] == "87" and df[["hs", "tp"]].notna().all().all()


def test_guess_format(wave_dir):
    assert guess_format(wave_dir / "SWANOUT.DAT") == "swan"
    assert guess_format(wave_dir / "46097.txt") == "ndbc"
    assert guess_format(wave_dir / "single_year_hindcast_multiparam.csv") == "wpto"


def test_generic_csv_aliases_and_missing(tmp_path):
    p = tmp_path / "w.csv"
    p.write_text("Time,Longitude,Latitude,Hm0,Peak_Period,Station\n"
                 "2001-01-01T00:00,49.5,37.6,1.2,5.0,A\n"
                 "2001-01-01T01:00,49.5,37.6,MM,5.5,A\n"
                 "2001-01-01T02:00,49.5,37.6,,6.0,B\n")
    df = read_hindcast(p, "csv", depth=9.0)
    assert df["hs"].iloc[0] == 1.2 and df["hs"].isna().sum() == 2
    assert df["tp"].tolist() == [5.0, 5.5, 6.0] and (df["depth"] == 9.0).all()
    assert df["point_id"].tolist() == ["A", "A", "B"]
    assert df["time"].iloc[2] == pd.Timestamp("2001-01-01 02:00")


def test_netcdf_round_trip(tmp_path):
    import xarray as xr

    from oswec_ros.config import load_sites
    from oswec_ros.site.synthetic import synthetic_hindcast, write_hindcast

    ds = synthetic_hindcast(load_sites(), years=1, points_per_port=1, bad_records=False)
    path = tmp_path / "h.nc"
    write_hindcast(ds, path)
    df = read_hindcast(path, chunk_size=5000)
    ref = xr.open_dataset(path)
    assert len(df) == ref.sizes["point"] * ref.sizes["time"]
    t0 = df[df["time"] == ref["time"].values[0]]
    np.testing.assert_allclose(t0["hs"], ref["hs"].values[:, 0].astype(float))
    np.testing.assert_allclose(t0["depth"], ref["depth"].values)
    assert t0["point_id"].tolist() == list(ref["point_id"].values)
    # packing keeps 1 mm
    np.testing.assert_allclose(t0["hs"], ds["hs"].values[:, 0], atol=6e-4)


# ------------------------------------------------------------------ bad input
def test_unknown_format_and_missing_file(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("hs,tp\n1,2\n")
    with pytest.raises(HindcastError, match="unknown hindcast format 'grib'"):
        iter_hindcast(p, "grib")
    with pytest.raises(HindcastError, match="no such file"):
        read_hindcast(tmp_path / "nope.csv")
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(HindcastError, match="empty file"):
        read_hindcast(tmp_path / "empty.csv")


def test_wrong_columns(tmp_path):
    p = tmp_path / "w.csv"
    p.write_text("date,speed,gust\n2001-01-01,3,4\n")
    with pytest.raises(HindcastError, match="needs a height column.*found date, speed, gust"):
        read_hindcast(p, "csv")


def test_truncated_swan_file(wave_dir, tmp_path):
    text = (wave_dir / "SWANOUT.DAT").read_text()
    cut = tmp_path / "cut.dat"
    cut.write_text(text[: text.rindex("1.00083") + 4])  # stops inside a row
    with pytest.raises(HindcastError, match=r"line 10207: fewer fields than the header \(truncated"):
        read_hindcast(cut, "swan")


def test_garbage_value_is_located(wave_dir, tmp_path):
    lines = (wave_dir / "SWANOUT.DAT").read_text().splitlines(keepends=True)
    lines[20] = lines[20].replace("1.00", "x.00", 1)
    bad = tmp_path / "bad.dat"
    bad.write_text("".join(lines))
    with pytest.raises(HindcastError, match="line 21"):
        read_hindcast(bad, "swan")


def test_swan_without_header(tmp_path):
    p = tmp_path / "noheader.dat"
    p.write_text("0. 0. 1.0 0. 9.5 0.\n")
    with pytest.raises(HindcastError, match="no SWAN TABLE header"):
        read_hindcast(p, "swan")


def test_wpto_without_meta(wave_dir, tmp_path):
    p = tmp_path / "w.csv"
    shutil.copy(wave_dir / "single_year_hindcast_multiparam.csv", p)
    with pytest.raises(HindcastError, match="meta file"):
        read_hindcast(p, "wpto")
