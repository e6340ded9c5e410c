"""PINO with the road grade (issue 11): grade from elevation over distance, the grade term in the loss against
hand computation, ``fit.grade`` in ``vega pino estimate --json``, flat logs exactly as before."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from vega_core.cli import main
from vega_core.energy.physics import battery_power_w
from vega_core.pino.baseline import log_power
from vega_core.pino.logs import concat_logs, load_log, resample
from vega_core.pino.losses import P_SCALE_W, HybridLoss, predict_power
from vega_core.pino.space import to_unit

TESLA = "driving/tesla_model3/Tesla3_full.csv"
BMW_HILLY = "driving/bmw_i3/TripA12.csv.gz"  # 86 m of relief
BMW_FLAT = "driving/bmw_i3/TripA04.csv.gz"  # elevation constant at 582 m: nothing to derive a grade from
SIN = 0.05  #: the synthetic road's inclination, sin(alpha)
THETA = np.array([0.28, 0.009, 1500.0, 600.0, 0.9, 0.7])  #: Cd, Crr, m, P_aux, eta, mu


def _hill_log(stop: bool = True):
    """A 10 Hz drive up a constant 5 % incline (elevation rises 0.05 m per metre driven, whole-metre steps as
    the BMW logs have), with a 20-s stop in the middle."""
    t = np.arange(0.0, 240.0, 0.1)
    v = 12.0 + 3.0 * np.sin(t / 9.0)
    if stop:
        v[(t > 100) & (t < 120)] = 0.0
    s = np.concatenate([[0.0], np.cumsum(v[1:] * 0.1)])
    z = np.floor(400.0 + SIN * s)
    p = np.full_like(t, 9000.0)
    return resample(t, v, p, elev=z, name="hill"), s


def _hand_power_w(v, a, sin_alpha, theta, area):
    """Eq. P_bat with the grade term, typed out here on purpose (the check of the library's physics)."""
    cd, crr, m, paux, eta, mu = theta
    pm = 0.5 * 1.225 * area * cd * v**3 + crr * m * 9.81 * v + m * a * v + m * 9.81 * v * sin_alpha
    return np.where(pm > 0, pm / eta, mu * pm) + paux


def test_grade_from_elevation_over_distance():
    log, s = _hill_log()
    assert log.has_grade and log.meta["grade_smooth_m"] == 200.0
    inner = (s > 250) & (s < s[-1] - 250)  # farther than a smoothing window from both ends
    # within 0.3 % grade (the 1-m elevation steps leave a small ripple after the 200-m moving average)
    np.testing.assert_allclose(log.grade[inner], SIN, atol=3e-3)
    assert abs(np.mean(log.grade[inner]) - SIN) < 5e-4
    stopped = log.v_ms == 0
    assert stopped.sum() > 150 and np.all(np.abs(log.grade[stopped] - SIN) < 3e-3)  # v = 0: no spike
    assert np.all(np.abs(log.grade) <= 0.15)
    np.testing.assert_array_equal(log.sin_alpha, log.grade)  # dz/ds over the distance driven is sin(alpha)
    flat = resample(np.arange(0.0, 240.0, 0.1), np.full(2400, 12.0), np.full(2400, 9000.0),
                    elev=np.full(2400, 400.0))
    assert not flat.has_grade and flat.sin_alpha == 0.0 and flat.meta["grade_off"] == "constant elevation"
    off = resample(np.arange(0.0, 240.0, 0.1), log.v_ms, log.p_bat_w, elev=log.elev_m, use_grade=False)
    assert not off.has_grade and off.sin_alpha == 0.0


def test_elevation_jump_is_not_a_hill():
    """A sensor jump (GPS altitude re-acquired after a garage: +20 m within a metre of road) is taken out."""
    t = np.arange(0.0, 240.0, 0.1)
    v = 12.0 + 3.0 * np.sin(t / 9.0)
    s = np.concatenate([[0.0], np.cumsum(v[1:] * 0.1)])
    z = np.floor(400.0 + SIN * s) + 20.0 * (s > 1500.0)
    log = resample(t, v, np.full_like(t, 9000.0), elev=z, name="jump")
    inner = (s > 250) & (s < s[-1] - 250)
    near = np.abs(s - 1500.0) < 200.0  # the jump's 5-m step may also hold a 1-m quantum: <= 0.5 % over 200 m
    np.testing.assert_allclose(log.grade[inner & ~near], SIN, atol=3e-3)
    np.testing.assert_allclose(log.grade[near], SIN, atol=5e-3)
    assert log.meta["elev_jumps"] == 1 and log.meta["elev_jumps_net_m"] == pytest.approx(20.0, abs=1.5)


def test_grade_term_in_loss_against_hand_computation():
    log, _ = _hill_log()
    area = 2.38
    d64 = torch.float64

    def t(x):
        return torch.as_tensor(np.asarray(x)[None], dtype=d64)

    theta_t = torch.as_tensor(THETA[None], dtype=d64)
    p_grade = predict_power(theta_t, t(log.v_ms), t(log.a_ms2), torch.tensor([area], dtype=d64),
                            t(log.grade))[0].numpy()
    hand = _hand_power_w(log.v_ms, log.a_ms2, log.grade, THETA, area)
    np.testing.assert_allclose(p_grade, hand, rtol=1e-12, atol=1e-6)
    # the grade term itself: m g v sin(alpha) on the traction side is m g v sin(alpha) / eta of battery power
    p_flat = predict_power(theta_t, t(log.v_ms), t(log.a_ms2), torch.tensor([area], dtype=d64))[0].numpy()
    drive = (hand > THETA[3] + 1.0) & (_hand_power_w(log.v_ms, log.a_ms2, 0.0, THETA, area) > THETA[3] + 1.0)
    assert drive.mean() > 0.5
    np.testing.assert_allclose((p_grade - p_flat)[drive],
                               (THETA[2] * 9.81 * log.v_ms * log.grade / THETA[4])[drive], rtol=1e-9)
    # the hybrid loss's data and physics terms see the grade exactly
    loss = HybridLoss()
    z = torch.as_tensor(to_unit(THETA)[None], dtype=d64)
    mask = t(log.valid.astype(float))
    _, parts = loss(z, theta_t, t(log.v_ms), t(log.a_ms2), t(log.p_bat_w), mask, torch.tensor([area], dtype=d64),
                    sin_alpha=t(log.grade))
    r = (log.p_bat_w - hand)[log.valid] / P_SCALE_W
    assert parts["data"] == pytest.approx(float(np.mean(r**2)), rel=1e-12)
    assert parts["phys"] == pytest.approx(float(np.mean(r) ** 2), rel=1e-12)
    # numpy side (baseline, fit metrics) is the same equation
    np.testing.assert_allclose(log_power(THETA, log, area), hand, rtol=1e-12, atol=1e-6)


def test_flat_logs_unchanged(mirror):
    """Logs without elevation: sin(alpha) = 0 and the power is the paper's flat equation, bit for bit."""
    tesla = load_log(mirror / TESLA)
    assert not tesla.has_grade and tesla.sin_alpha == 0.0
    flat = battery_power_w(tesla.v_ms, tesla.a_ms2, *THETA[:3], 2.22, THETA[3], THETA[4], THETA[5])
    np.testing.assert_array_equal(log_power(THETA, tesla, 2.22), flat)
    d = torch.float64
    v, a = torch.as_tensor(tesla.v_ms[None], dtype=d), torch.as_tensor(tesla.a_ms2[None], dtype=d)
    th = torch.as_tensor(THETA[None], dtype=d)
    got = predict_power(th, v, a, torch.tensor([2.22], dtype=d))
    c = [th[:, k : k + 1] for k in range(6)]
    want = battery_power_w(v, a, c[0], c[1], c[2], torch.tensor([[2.22]], dtype=d), c[3], c[4], c[5])
    assert torch.equal(got, want)


def test_bmw_grade_and_kinematic_acceleration(mirror):
    log = load_log(mirror / BMW_HILLY)
    assert log.has_grade and np.abs(log.grade).max() > 0.02
    off = load_log(mirror / BMW_HILLY, use_grade=False)
    assert not off.has_grade
    np.testing.assert_array_equal(log.a_ms2, off.a_ms2)  # the grade is not folded into the acceleration
    # integrated rise over the trip = the logged elevation change less the sensor jumps taken out (two on this
    # trip, 11 m and 7 m within 5 m of road); the smoothing keeps the net climb
    assert log.meta["elev_jumps"] == 2 and log.meta["elev_jumps_m"] > 15
    rise = np.sum(log.grade * log.v_ms / log.rate_hz)
    assert rise == pytest.approx(log.elev_m[-1] - log.elev_m[0] - log.meta["elev_jumps_net_m"], abs=3.0)
    assert np.abs(log.grade).max() < 0.06
    assert not load_log(mirror / BMW_FLAT).has_grade
    joined = concat_logs([load_log(mirror / BMW_FLAT), log])
    assert joined.has_grade and np.all(joined.grade[: len(load_log(mirror / BMW_FLAT))] == 0)
    np.testing.assert_array_equal(joined.grade[-len(log):], log.grade)
    assert log.slice_time(0, 300).has_grade and log.decimate(10).grade.shape == (len(log) // 10,)


def _estimate_json(capsys, *args) -> dict:
    assert main(["pino", "estimate", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_fit_grade_flag(mirror, capsys):
    bmw = _estimate_json(capsys, "--csv", mirror / BMW_HILLY)
    assert bmw["fit"]["grade"] is True and bmw["log"]["grade_smooth_m"] == 200.0 and bmw["fit"]["r2"] > 0.8
    flat = _estimate_json(capsys, "--csv", mirror / BMW_HILLY, "--flat")
    assert flat["fit"]["grade"] is False
    tesla = _estimate_json(capsys, "--csv", mirror / TESLA, "--t1", "300")
    assert tesla["fit"]["grade"] is False
