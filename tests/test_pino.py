"""PINO: loaders, bad input, operator, synthetic recovery, real-log protocols (Tesla time split, BMW by trip)."""

from __future__ import annotations

import gzip

import numpy as np
import pytest
import torch

from vega_core.energy.physics import battery_power_w
from vega_core.pino.baseline import fit_metrics, least_squares_fit, log_power
from vega_core.pino.estimate import estimate_params
from vega_core.pino.logs import DriveLog, check_window, load_log, resample
from vega_core.pino.operator import OperatorConfig, ParamOperator, SpectralConv1d
from vega_core.pino.space import HI, LO, PARAM_NAMES
from vega_core.pino.synthetic import CARS, synthetic_drive
from vega_core.pino.train import (
    BMW_I3_AREA_M2,
    CHECKPOINT,
    TESLA_AREA_M2,
    TESLA_SPLIT_S,
    bmw_split,
    load_operator,
)

TESLA = "driving/tesla_model3/Tesla3_full.csv"


@pytest.fixture(scope="module")
def model():
    return load_operator()


@pytest.fixture(scope="module")
def tesla(mirror):
    return load_log(mirror / TESLA)


# ---------------------------------------------------------------------------- loaders
def test_tesla_loader(tesla):
    assert tesla.source == "tesla" and tesla.rate_hz == 10.0
    assert 950 < tesla.duration_s < 960 and tesla.valid.all()
    assert np.all(np.diff(tesla.t_s) > 0) and tesla.a_meas_ms2 is not None
    assert 0 <= tesla.v_ms.min() and tesla.v_ms.max() < 40
    assert tesla.p_bat_w.mean() > 0  # net discharge over a drive


def test_bmw_loader_power_sign(mirror):
    path = mirror / "driving/bmw_i3/TripA01.csv.gz"
    log = load_log(path)
    assert log.source == "bmw" and log.elev_m is not None and log.soc_pct is not None and log.grade is not None
    rows = gzip.decompress(path.read_bytes()).decode("latin-1").splitlines()
    hdr = rows[0].split(";")
    r = rows[1].split(";")
    u, i = float(r[hdr.index("Battery Voltage [V]")]), float(r[hdr.index("Battery Current [A]")])
    assert log.p_bat_w[0] == pytest.approx(-u * i, rel=1e-6)
    assert log.v_ms.max() < 45  # km/h converted to m/s
    assert np.abs(log.grade).max() <= 0.15


def _write_tesla(tmp_path, t, v, p, a=None, name="x.csv"):
    a = np.zeros_like(t) if a is None else a
    path = tmp_path / name
    with open(path, "w") as f:
        f.write("Time,Accuracy,Speed,BatteryPower,Acceleration\n")
        for row in zip(t, np.zeros_like(t), v, p, a, strict=True):
            f.write(",".join("" if np.isnan(x) else f"{x:.6g}" for x in row) + "\n")
    return path


def test_speed_in_kmh_rejected(tmp_path):
    t = np.arange(0, 300, 0.1)
    v = 60 + 50 * np.sin(t / 30)  # km/h values in an m/s column
    with pytest.raises(ValueError, match="km/h"):
        load_log(_write_tesla(tmp_path, t, v, np.full_like(t, 5000.0)))


def test_all_nan_power_rejected(tmp_path):
    t = np.arange(0, 300, 0.1)
    with pytest.raises(ValueError, match="battery power column is all NaN"):
        load_log(_write_tesla(tmp_path, t, 10 + np.sin(t), np.full_like(t, np.nan)))


def test_unknown_header_rejected(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(ValueError, match="unrecognised drive-log header"):
        load_log(p)


def test_gaps_and_nans_flagged(tmp_path):
    t = np.arange(0, 400, 0.1)
    v = 10 + 5 * np.sin(t / 20)
    p = 5000 + 100 * v
    p[100:105] = np.nan  # short hole: bridged
    keep = (t < 200) | (t > 230)  # 30 s gap in time stamps: flagged
    log = load_log(_write_tesla(tmp_path, t[keep], v[keep], p[keep]))
    assert log.valid[50:150].all()
    gap = (log.t_s > 201) & (log.t_s < 229)
    assert not log.valid[gap].any() and log.valid.mean() > 0.9


def test_bad_windows_rejected(tesla):
    with pytest.raises(ValueError, match="too short"):
        check_window(tesla.slice_time(0, 60))
    t = np.arange(0, 600, 0.1)
    const = resample(t, np.full_like(t, 20.0), np.full_like(t, 9000.0), name="cruise")
    with pytest.raises(ValueError, match="constant"):
        check_window(const)
    with pytest.raises(ValueError, match="barely moves"):
        check_window(resample(t, np.zeros_like(t), np.full_like(t, 500.0), name="parked"))


# ---------------------------------------------------------------------------- physics / identifiability
def test_exact_scaling_degeneracy():
    """(Cd s, Crr, m s, P_aux, eta s, mu / s) gives the same battery power: m, eta, mu, Cd are not separately
    identifiable from power data (the reason for the optional mass anchor)."""
    log = synthetic_drive("model3", seed=3)
    cd, crr, m, paux, eta, mu = log.meta["theta"]
    p1 = battery_power_w(log.v_ms, log.a_ms2, cd, crr, m, 2.22, paux, eta, mu)
    s = 1.08
    p2 = battery_power_w(log.v_ms, log.a_ms2, cd * s, crr, m * s, 2.22, paux, eta * s, mu / s)
    np.testing.assert_allclose(p1, p2, rtol=1e-12, atol=1e-9)


# ---------------------------------------------------------------------------- operator
def test_spectral_conv_shapes_and_length_invariance():
    sc = SpectralConv1d(3, 5, 4)
    assert sc(torch.randn(2, 3, 50)).shape == (2, 5, 50)
    op = ParamOperator(OperatorConfig(width=8, modes=4, n_layers=1, hidden=8))
    v = torch.rand(2, 300) * 20
    z300 = op(v, torch.zeros_like(v), torch.rand(2, 300) * 1e4, torch.tensor([2.2, 2.4]))
    assert z300.shape == (2, 6) and bool(((z300 > 0) & (z300 < 1)).all())
    v6 = torch.rand(1, 600) * 20
    assert op(v6, torch.zeros_like(v6), v6 * 100, torch.tensor([2.2])).shape == (1, 6)


def test_shipped_checkpoint_small():
    assert CHECKPOINT.is_file() and CHECKPOINT.stat().st_size < 2_000_000
    assert CHECKPOINT.with_suffix(".json").is_file()


# ---------------------------------------------------------------------------- synthetic recovery
@pytest.mark.parametrize("car", list(CARS))
def test_synthetic_recovery(model, car):
    """Held-out 15-min synthetic drives (seeds never used in training). With a known-mass anchor all six
    parameters meet the issue's tolerances; without it, the identifiable combinations do."""
    area = CARS[car]["A_m2"]
    for seed in (90_001, 90_002):
        log = synthetic_drive(car, seed=seed)
        th = log.meta["theta"]
        est = estimate_params(log, model=model, area_m2=area, mass_kg=float(th[2]))
        cd, crr, m, paux, eta, mu = est.theta
        assert abs(cd / th[0] - 1) < 0.03, (car, seed, "Cd*A", cd)
        assert abs(crr / th[1] - 1) < 0.15, (car, seed, "Crr", crr)
        assert abs(eta / th[4] - 1) < 0.03, (car, seed, "eta", eta)
        assert abs(paux - th[3]) < 150, (car, seed, "P_aux", paux)
        assert abs(mu / th[5] - 1) < 0.05, (car, seed, "mu", mu)
        free = estimate_params(log, model=model, area_m2=area)
        got, want = free.identifiable(), _ident(th, area)
        for k, tol in {"CdA_over_eta_m2": 0.03, "Crr": 0.15, "m_over_eta_kg": 0.05, "mu_m_kg": 0.05}.items():
            assert abs(got[k] / want[k] - 1) < tol, (car, seed, k, got[k], want[k])
        assert abs(got["P_aux_w"] - want["P_aux_w"]) < 150
        # the refinement must not be worse than the raw operator on its own window
        assert free.fit["rmse_w"] <= free.fit_raw["rmse_w"] + 1.0


def _ident(th, area):
    from vega_core.pino.estimate import identifiable

    return identifiable(th, area)


# ---------------------------------------------------------------------------- real logs
def test_tesla_time_split(model, tesla):
    """Authors' protocol: estimate on the first 757 s, battery-power fit on the last 200 s."""
    train_part, test_part = tesla.slice_time(0, TESLA_SPLIT_S), tesla.slice_time(TESLA_SPLIT_S, 1e9)
    est = estimate_params(train_part, model=model, area_m2=TESLA_AREA_M2)
    fit = fit_metrics(log_power(est.theta, test_part, TESLA_AREA_M2), test_part.p_bat_w, test_part.valid)
    assert fit["mae_w"] <= 1200 and fit["r2"] >= 0.97, fit
    p = est.params
    assert 0.18 < p["Cd"] < 0.35 and 0.005 < p["Crr"] < 0.015 and 1600 < p["m_kg"] < 2600
    assert 0.7 < p["eta"] < 0.98 and 0.4 < p["mu"] <= 0.95 and 300 < p["P_aux_w"] < 2500
    ls = least_squares_fit(train_part, TESLA_AREA_M2)
    ls_fit = fit_metrics(log_power(ls["theta"], test_part, TESLA_AREA_M2), test_part.p_bat_w)
    assert fit["mae_w"] <= 1.03 * ls_fit["mae_w"], (fit, ls_fit)


def test_bmw_by_trip(model, mirror):
    """Train on some trips, report the fit on others (subset to keep the test short)."""
    from vega_core.pino.logs import concat_logs

    train_f, test_f = bmw_split(sorted((mirror / "driving/bmw_i3").glob("Trip*.csv*")))
    assert not set(train_f) & set(test_f)
    tr = concat_logs([load_log(f) for f in train_f[:6]], name="bmw-train")
    te = [load_log(f) for f in test_f[:3]]
    est = estimate_params(tr, model=model, area_m2=BMW_I3_AREA_M2)
    pred = np.concatenate([log_power(est.theta, lg, BMW_I3_AREA_M2) for lg in te])
    fit = fit_metrics(pred, np.concatenate([lg.p_bat_w for lg in te]), np.concatenate([lg.valid for lg in te]))
    assert fit["r2"] > 0.85, fit
    p = est.params
    assert 1150 < p["m_kg"] < 1700 and 0.22 < p["Cd"] < 0.38, p


def test_params_within_ranges(model, tesla):
    est = estimate_params(tesla, model=model)
    assert np.all(est.theta >= LO) and np.all(est.theta <= HI)
    assert set(est.params) == set(PARAM_NAMES)


def test_synthetic_drive_is_a_drivelog():
    log = synthetic_drive("i3", seed=5)
    assert isinstance(log, DriveLog) and log.duration_s == pytest.approx(900.0, abs=0.2)
    assert log.v_ms.max() > 15 and (log.v_ms < 0.5).mean() > 0.01


def test_kmh_in_ms_column_caught_by_acceleration(tmp_path):
    """Urban km/h values stay below any max-speed threshold; the acceleration column gives them away."""
    t = np.arange(0, 300, 0.1)
    v_ms = 8 + 6 * np.sin(t / 15)
    a = np.gradient(v_ms, t)
    with pytest.raises(ValueError, match="looks like km/h"):
        load_log(_write_tesla(tmp_path, t, v_ms * 3.6, np.full_like(t, 5000.0), a=a))
    ok = load_log(_write_tesla(tmp_path, t, v_ms, np.full_like(t, 5000.0), a=a, name="ok.csv"))
    assert ok.v_ms.max() < 15


def test_bmw_hvac_subtraction(mirror):
    """Winter trip with heater peaks: subtracting the logged HVAC power makes the constant-P_aux model fit."""
    path = mirror / "driving/bmw_i3/TripB02.csv.gz"
    keep, sub = load_log(path), load_log(path, hvac="subtract")
    assert keep.p_hvac_w is not None and keep.p_hvac_w.max() > 5000
    np.testing.assert_allclose(keep.p_bat_w - sub.p_bat_w, keep.p_hvac_w, atol=1e-6)
    r_keep = least_squares_fit(keep, BMW_I3_AREA_M2)["fit"]["r2"]
    r_sub = least_squares_fit(sub, BMW_I3_AREA_M2)["fit"]["r2"]
    assert r_sub > 0.9 and r_sub > r_keep + 0.1
    with pytest.raises(ValueError, match="hvac"):
        load_log(mirror / TESLA, hvac="subtract")
