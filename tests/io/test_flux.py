"""AmeriFlux BASE and FLUXNET half-hourly readers, on files written here to the published
layout (AmeriFlux "Data Variables", FP-Standard: TIMESTAMP_START/TIMESTAMP_END as
YYYYMMDDHHMM in local standard time, -9999 missing, position qualifiers _H_V_R, _PI, _F,
_SD/_N statistics, BASE's two "# Site" / "# Version" comment lines; FLUXNET2015 FULLSET HH:
VAR_F with VAR_F_QC, 0 = measured)."""

import datetime as dt
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from invphys import load_run
from invphys.internal._errors import ColumnError, RunFileError, TimeError
from invphys.io._flux import resolve_column
from invphys.io._logs import ColumnRequest, align, model_grid, parse_timezone, read_log
from invphys.io._surfrad import read_surfrad
from invphys.models.solar import solar_position

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "ameriflux-alamosa"

BASE = """# Site: US-Xyz
# Version: 1-5
TIMESTAMP_START,TIMESTAMP_END,TA_1_2_1,TA_1_1_1,TA_PI_F_1_1_1,TA_1_1_1_SD,RH,PA,WS,SW_IN_1_1_1,SW_IN_1_1_2,LW_IN,LW_OUT,H,LE
201607011100,201607011130,21.0,20.0,19.0,0.3,50,85.0,2.0,700,702,330,450,120,300
201607011130,201607011200,22.0,-9999,19.5,0.3,49,85.0,2.1,750,752,331,455,125,310
201607011200,201607011230,23.0,22.0,20.0,0.3,48,85.1,2.2,800,802,332,460,130,320
"""


def req(column, quantity, key=None):
    return ColumnRequest(column, None, quantity, key or f"[logs.f] columns.{quantity}")


def write(tmp_path, text, name="US-Xyz_BASE_HH_1-5.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_base_file_variables_units_and_missing(tmp_path):
    p = write(tmp_path, BASE)
    cols = {
        "t": req("TA", "air_temperature"),
        "rh": req("relative_humidity", "relative_humidity"),  # an invphys name
        "p": req("PA", "pressure"),
        "sw": req("SW_IN", "shortwave_down"),
        "lwu": req("LW_OUT", "longwave_up"),
    }
    tab = read_log(p, cols, format="ameriflux", timezone=parse_timezone("-06:00"))
    # TA_1_1_1 (the top position, V = 1) over TA_1_2_1; -9999 is missing; deg C -> K
    np.testing.assert_allclose(tab.values["t"], [293.15, np.nan, 295.15])
    np.testing.assert_allclose(tab.values["rh"], [0.50, 0.49, 0.48])  # % -> fraction
    np.testing.assert_allclose(tab.values["p"], [85000.0, 85000.0, 85100.0])  # kPa -> Pa
    np.testing.assert_allclose(tab.values["sw"], [700.0, 750.0, 800.0])  # replicate 1 of 2
    assert tab.lines.tolist() == [4, 5, 6]  # physical lines: 2 comments and the header
    # local standard time 11:00 at UTC-6 is 17:00 UTC; each record its own half hour
    lo, hi = tab.intervals
    assert lo[0] == pd.Timestamp("2016-07-01T17:00Z") and hi[0] == pd.Timestamp("2016-07-01T17:30Z")
    assert list(tab.time) == list(lo)
    assert any("TA read from TA_1_1_1 (of TA_1_1_1, TA_1_2_1)" in w for w in tab.warnings)


def test_an_iana_timezone_means_its_standard_offset(tmp_path):
    # July in Denver is MDT (UTC-6), but AmeriFlux times are MST (UTC-7) all year
    p = write(tmp_path, BASE)
    tab = read_log(
        p, {"t": req("TA", "air_temperature")}, format="ameriflux",
        timezone=parse_timezone("America/Denver"),
    )  # fmt: skip
    assert tab.intervals[0][0] == pd.Timestamp("2016-07-01T18:00Z")


def test_qualifier_rule():
    h = ["TA_1_2_1", "TA_2_1_1", "TA_1_1_A", "TA_1_1_1", "TA_1", "TA_PI_1_1_1", "TA_F_1_1_1",
         "TA_1_1_1_N", "TA_1_1_A_SD"]  # fmt: skip
    col, others = resolve_column("ameriflux", "TA", h)
    assert col == "TA_1_1_A"  # the replicate average at the top position
    assert others == ["TA_1_1_1", "TA_1_2_1", "TA_2_1_1", "TA_1", "TA_PI_1_1_1"]
    assert resolve_column("ameriflux", "TA", ["TA", "TA_1_2_1"])[0] == "TA"  # TA is _1_1_1
    assert resolve_column("ameriflux", "TA_1_2_1", h) == ("TA_1_2_1", [])  # a named column
    assert resolve_column("ameriflux", "TA", ["TA_F_1_1_1"]) == (None, [])  # gap-filled only


def test_picking_a_column_in_the_run_file(tmp_path):
    write(tmp_path, BASE, "flux.csv")
    (tmp_path / "run.toml").write_text(
        RUN.format(columns='columns.air_temperature = "TA_1_2_1"\n'
                   'columns.shortwave_down = "SW_IN"\ncolumns.longwave_down = "LW_IN"\n'
                   'columns.wind_speed = "WS"')
    )  # fmt: skip
    run = load_run(tmp_path / "run.toml")
    assert run.alignment["f"]["method"] == "interval_mean"
    # the step at 11:20 local (window 11:15-11:25), inside the first record: near TA_1_2_1's 21
    # degC (a little above: the record after is warmer), not TA_1_1_1's 20
    assert run.drivers["air_temperature"][2] == pytest.approx(294.15, abs=0.25)


def test_default_columns_and_missing_pressure(tmp_path):
    write(tmp_path, BASE.replace(",PA,", ",PA_X,"), "flux.csv")
    (tmp_path / "run.toml").write_text(RUN.format(columns=""))
    run = load_run(tmp_path / "run.toml")  # PA is optional: left out, not an error
    assert "pressure" not in run.drivers
    assert set(run.drivers) >= {"air_temperature", "relative_humidity", "wind_speed"}


def test_errors_name_the_file_line_and_what_was_expected(tmp_path):
    p = write(tmp_path, BASE.replace("201607011130,201607011200", "201607011130,2016070112"))
    cols = {"t": req("TA", "air_temperature")}
    tz = parse_timezone("-06:00")
    with pytest.raises(TimeError, match=r"_1-5\.csv, line 5, column 'TIMESTAMP_END'.*YYYYMMDDHHMM"):
        read_log(p, cols, format="ameriflux", timezone=tz)
    p = write(tmp_path, BASE)
    with pytest.raises(TimeError, match=r"local standard time.*\[site\] timezone"):
        read_log(p, cols, format="ameriflux")
    with pytest.raises(ColumnError, match=r"line 3.*no ameriflux column for T_CANOPY"):
        read_log(p, {"ts": req("T_CANOPY", "surface_temperature")}, format="ameriflux",
                 timezone=tz)  # fmt: skip
    with pytest.raises(ColumnError, match=r"unknown flux-network variable.*did you mean \"TA\""):
        read_log(p, {"t": req("TAA", "air_temperature")}, format="ameriflux", timezone=tz)
    with pytest.raises(ColumnError, match=r"measures another quantity.*found RH"):
        read_log(p, {"t": req("RH", "air_temperature")}, format="ameriflux", timezone=tz)


def test_time_label_with_a_flux_format_is_a_config_error(tmp_path):
    write(tmp_path, BASE, "flux.csv")
    (tmp_path / "run.toml").write_text(RUN.format(columns='time_label = "end"'))
    with pytest.raises(RunFileError, match=r"\[logs\.f\] time_label.*TIMESTAMP_START"):
        load_run(tmp_path / "run.toml")


FLUXNET = """TIMESTAMP_START,TIMESTAMP_END,TA_F,TA_F_QC,TA_ERA,SW_IN_F,SW_IN_F_QC,LW_IN_F,LW_IN_F_QC,PA_F,PA_F_QC,WS_F,WS_F_QC,RH,SW_OUT,LW_OUT,LE_F_MDS
201401010000,201401010030,-5.0,0,-4.0,0.0,0,250,0,99.0,0,1.0,0,80,0.0,290,-9999
201401010030,201401010100,-5.5,2,-4.5,0.0,0,251,2,99.0,0,1.1,0,81,0.0,288,5
201401010100,201401010130,-6.0,0,-5.0,0.0,0,252,0,99.1,0,1.2,0,82,-9999,287,6
"""


def test_fluxnet_keeps_measured_records_only(tmp_path):
    p = write(tmp_path, FLUXNET, "FLX_XX-Xyz_FLUXNET2015_FULLSET_HH_2014-2014_1-4.csv")
    cols = {
        "t": req("TA", "air_temperature"),
        "lw": req("LW_IN", "longwave_down"),
        "swu": req("SW_OUT", "shortwave_up"),
        "era": req("TA_ERA", "air_temperature"),  # a column named: read as it is
    }
    tab = read_log(p, cols, format="fluxnet", timezone=parse_timezone("+01:00"))
    np.testing.assert_allclose(tab.values["t"], [268.15, np.nan, 267.15])  # QC 2: gap-filled
    np.testing.assert_allclose(tab.values["lw"], [250.0, np.nan, 252.0])
    np.testing.assert_allclose(tab.values["swu"], [0.0, 0.0, np.nan])  # -9999
    np.testing.assert_allclose(tab.values["era"], [269.15, 268.65, 268.15])
    assert tab.intervals[0][0] == pd.Timestamp("2013-12-31T23:00Z")


RUN = """
[site]
latitude = 40.0
longitude = -90.0
timezone = "-06:00"
[logs.f]
format = "ameriflux"
path = "flux.csv"
{columns}
[model]
conduction = "semi_infinite"
time_step = "10min"
[[surfaces]]
material = "grass"
[[sensors]]
name = "lw"
kind = "longwave_up"
log = "f"
column = "LW_OUT"
"""


# --------------------------------------------------------------------------------------------
# the interval convention against the data's own radiation peak
# --------------------------------------------------------------------------------------------
def _centroid_minutes(times: pd.DatetimeIndex, sw: np.ndarray) -> float:
    """The irradiance-weighted mean time of day [min UTC]: solar noon on a clear day."""
    m = (times - times[0].normalize()).total_seconds().to_numpy() / 60
    ok = np.isfinite(sw)
    return float(np.sum(m[ok] * sw[ok]) / np.sum(sw[ok]))


def test_interval_convention_puts_the_radiation_peak_at_solar_noon():
    """The example's AmeriFlux file (the SURFRAD Alamosa day, 2016-01-01, in half-hour means
    stamped in MST) read by the reader and aligned onto 5-min steps: its shortwave centroid is
    solar noon, from the solar position at the site (the zenith's minimum)."""
    site_lat, site_lon = 37.70, -105.92
    day = pd.date_range("2016-01-01T12:00Z", "2016-01-01T23:59Z", freq="1min")
    zen = np.asarray(solar_position(day, site_lat, site_lon)["zenith"])
    noon = float(np.argmin(zen)) + 12 * 60  # [min UTC], about 19:07 UTC
    raw = read_surfrad()  # the 1-min data the file was made from: the day is symmetric
    assert _centroid_minutes(raw.index, raw["shortwave_down"].to_numpy()) == pytest.approx(
        noon, abs=3
    )
    tab = read_log(
        EXAMPLE / "US-xSL_BASE_HH.csv", {"sw": req("SW_IN", "shortwave_down")},
        format="ameriflux", timezone=parse_timezone("-07:00"),
    )  # fmt: skip
    step = pd.Timedelta("5min")
    grid = model_grid(tab.intervals[0][0], tab.intervals[1][-1], step)
    sw, how = align(tab.time, tab.values["sw"], grid, step, step * 3, intervals=tab.intervals)
    assert how == "interval_mean"
    assert _centroid_minutes(grid, sw) == pytest.approx(noon, abs=3)
    # the records read as samples at either stamp miss noon by a quarter of an hour
    lo, hi = tab.intervals
    assert _centroid_minutes(lo, tab.values["sw"]) == pytest.approx(noon - 15, abs=3)
    assert _centroid_minutes(hi, tab.values["sw"]) == pytest.approx(noon + 15, abs=3)


def test_the_example_run_loads():
    run = load_run(EXAMPLE / "run.toml")
    assert run.alignment["flux"] == {"method": "interval_mean", "spacing_s": 1800.0,
                                     "time_label": "file"}  # fmt: skip
    assert run.time[0] == pd.Timestamp("2016-01-01T00:00Z")  # 17:00 MST on Dec 31
    assert run.observations["lw_out"].n_valid == run.n_steps
    assert not run.warnings


def test_standard_offset_of_a_southern_zone():
    from invphys.io._flux import _standard_offset

    tz = parse_timezone("Australia/Sydney")  # AEST +10, AEDT +11 in January
    off = _standard_offset(tz, pd.Timestamp("2016-01-15 12:00"))
    assert off.utcoffset(None) == dt.timedelta(hours=10)


# --------------------------------------------------------------------------------------------
# the turbulent and ground fluxes and net radiation, as flux sensors
# --------------------------------------------------------------------------------------------
def _fluxnet_day() -> str:
    """A FLUXNET2015 FULLSET HH day written to the published layout: the consolidated
    meteorology (VAR_F, VAR_F_QC) and the fluxes' MDS gap filling (H_F_MDS, LE_F_MDS,
    G_F_MDS with _QC, 0 = measured) and NETRAD; record 5 of H gap-filled (QC 1), record 7
    of LE missing (-9999)."""
    head = (
        "TIMESTAMP_START,TIMESTAMP_END,TA_F,TA_F_QC,SW_IN_F,SW_IN_F_QC,LW_IN_F,LW_IN_F_QC,"
        "WS_F,WS_F_QC,RH,LW_OUT,H_F_MDS,H_F_MDS_QC,LE_F_MDS,LE_F_MDS_QC,G_F_MDS,G_F_MDS_QC,NETRAD"
    )
    rows = [head]
    t0 = pd.Timestamp("2014-07-01T00:00")
    for i in range(48):
        a, b = t0 + pd.Timedelta(minutes=30 * i), t0 + pd.Timedelta(minutes=30 * (i + 1))
        sw = max(0.0, 800 * np.sin(np.pi * (i - 12) / 24))
        h, le, g, rn = 0.3 * sw - 20, 0.4 * sw + 5, 0.1 * sw - 15, 0.8 * sw - 60
        rows.append(
            f"{a:%Y%m%d%H%M},{b:%Y%m%d%H%M},{15 + 8 * sw / 800:.2f},0,{sw:.1f},0,330,0,2.0,0,"
            f"60,{400 + 0.1 * sw:.1f},{h:.1f},{1 if i == 5 else 0},"
            f"{-9999 if i == 7 else round(le, 1)},0,{g:.1f},0,{rn:.1f}"
        )
    return "\n".join(rows) + "\n"


FLUX_RUN = """
[site]
latitude = 46.0
longitude = 7.0
timezone = "+01:00"
[logs.f]
format = "fluxnet"
path = "FLX_XX-Xyz_FLUXNET2015_FULLSET_HH_2014-2014_1-4.csv"
[model]
conduction = "{conduction}"
latent_heat = true
time_step = "30min"
[[surfaces]]
material = "grass"
[surfaces.parameters.albedo]
[[sensors]]
name = "lw"
kind = "longwave_up"
log = "f"
column = "LW_OUT"
[[sensors]]
name = "h"
kind = "sensible_heat_flux"
log = "f"
column = "H"
[[sensors]]
name = "le"
kind = "latent_heat_flux"
log = "f"
column = "latent_heat_flux"
[[sensors]]
name = "g"
kind = "ground_heat_flux"
log = "f"
column = "G"
{depth}
[[sensors]]
name = "rn"
kind = "net_radiation"
log = "f"
column = "NETRAD"
"""


def test_fluxnet_fluxes_feed_the_flux_sensors(tmp_path):
    text = _fluxnet_day()
    p = write(tmp_path, text, "FLX_XX-Xyz_FLUXNET2015_FULLSET_HH_2014-2014_1-4.csv")
    cols = {
        "h": req("H", "sensible_heat_flux"),
        "le": req("LE", "latent_heat_flux"),
        "g": req("ground_heat_flux", "ground_heat_flux"),  # an invphys name
        "rn": req("NETRAD", "net_radiation"),
    }
    tab = read_log(p, cols, format="fluxnet", timezone=parse_timezone("+01:00"))
    csv = pd.read_csv(p, na_values=[-9999])
    h = csv["H_F_MDS"].where(csv["H_F_MDS_QC"] == 0)  # gap-filled records dropped
    np.testing.assert_allclose(tab.values["h"], h.to_numpy())
    assert np.isnan(tab.values["h"][5]) and np.isnan(tab.values["le"][7])
    np.testing.assert_allclose(tab.values["g"], csv["G_F_MDS"].to_numpy())
    np.testing.assert_allclose(tab.values["rn"], csv["NETRAD"].to_numpy())

    from invphys.build import build_problem
    from invphys.scene import SurfaceFluxSensor

    (tmp_path / "run.toml").write_text(FLUX_RUN.format(conduction="semi_infinite", depth=""))
    run = load_run(tmp_path / "run.toml")
    problem = build_problem(run)
    kinds = {s.name: s.flux for s in problem.scene.sensors if isinstance(s, SurfaceFluxSensor)}
    assert kinds == {
        "h": "sensible_heat_flux",
        "le": "latent_heat_flux",
        "g": "ground_heat_flux",
        "rn": "net_radiation",
    }
    peak = {"h": "H_F_MDS", "le": "LE_F_MDS", "g": "G_F_MDS", "rn": "NETRAD"}
    for k, column in peak.items():  # every flux on the grid, in the file's W m-2
        o = run.observations[k]
        assert o.n_valid > 40
        assert np.nanmax(o.values) == pytest.approx(csv[column].max(), rel=0.05)
    values = {k: q.value for k, q in problem.physical_params.items()}
    out = problem.scene.predict(values)
    assert all(np.isfinite(np.asarray(out[k])).all() for k in kinds)


def test_a_fluxnet_plate_at_depth_needs_the_soil_column(tmp_path):
    write(tmp_path, _fluxnet_day(), "FLX_XX-Xyz_FLUXNET2015_FULLSET_HH_2014-2014_1-4.csv")
    path = tmp_path / "run.toml"
    path.write_text(FLUX_RUN.format(conduction="soil_column", depth="depth = 0.08"))
    g = next(s for s in load_run(path).sensors if s.name == "g")
    assert g.depth == 0.08
    path.write_text(FLUX_RUN.format(conduction="semi_infinite", depth="depth = 0.08"))
    with pytest.raises(RunFileError, match=r'depth.*conduction = "soil_column"'):
        load_run(path)


def test_ameriflux_flux_columns():
    h = ["H2O", "H_1_1_1", "H_PI_F_1_1_1", "LE", "G_2_1_1", "G_1_1_1", "G_1_1_1_SD",
         "GPP_PI_F", "NETRAD_1_1_1"]  # fmt: skip
    assert resolve_column("ameriflux", "G", h) == ("G_1_1_1", ["G_2_1_1"])
    assert resolve_column("ameriflux", "sensible_heat_flux", h) == ("H_1_1_1", [])
    assert resolve_column("ameriflux", "LE", h) == ("LE", [])
    assert resolve_column("ameriflux", "net_radiation", h) == ("NETRAD_1_1_1", [])
    assert resolve_column("fluxnet", "G", ["G_F_MDS", "G_F_MDS_QC"]) == ("G_F_MDS", [])
