"""Drive-log hardening (issue 16), on the real Tesla and BMW logs and variants of them made in tmp_path:
streaming parser, UTF-8 BOM, shuffled rows, stray/huge time stamps, long gaps, corrupt or truncated .gz."""

from __future__ import annotations

import gzip
import io
import warnings

import numpy as np
import pytest

from vega_core.pino import logs as L
from vega_core.pino.logs import load_log

TESLA = "driving/tesla_model3/Tesla3_full.csv"
BMW = "driving/bmw_i3/TripB02.csv.gz"
CHANNELS = ("t_s", "v_ms", "a_ms2", "p_bat_w", "valid", "a_meas_ms2", "elev_m", "soc_pct", "p_hvac_w", "grade")


@pytest.fixture(scope="module")
def tesla_lines(mirror):
    return (mirror / TESLA).read_text().splitlines()


@pytest.fixture(scope="module")
def tesla(mirror):
    return load_log(mirror / TESLA)


def _write(path, lines):
    path.write_text("\n".join(lines) + "\n")
    return path


def _same(a, b):
    for k in CHANNELS:
        x, y = getattr(a, k), getattr(b, k)
        assert (x is None) == (y is None), k
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=k)


def _genfromtxt(text: str, sep: str) -> np.ndarray:
    """The previous parser (np.genfromtxt over the whole body), as the reference for the streaming one."""
    lines = text.splitlines()
    body = "\n".join(ln for ln in lines[1:] if ln.strip())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return np.atleast_2d(np.genfromtxt(io.StringIO(body), delimiter=sep, dtype=np.float64,
                                           invalid_raise=False))


# ---------------------------------------------------------------------------- streaming parser
@pytest.mark.parametrize("rel,sep,cols", [(TESLA, ",", L._TESLA_COLUMNS), (BMW, ";", L._BMW_COLUMNS)])
def test_streaming_parser_equals_genfromtxt_on_real_logs(mirror, rel, sep, cols, monkeypatch):
    path = mirror / rel
    ref = _genfromtxt(L._read_text(path, "latin-1"), sep)
    header = L._read_text(path, "latin-1").split("\n", 1)[0].strip().split(sep)
    header = [c.strip() for c in header]
    for chunk in (L.READ_CHUNK_BYTES, 4096):  # also with many block boundaries inside rows
        monkeypatch.setattr(L, "READ_CHUNK_BYTES", chunk)
        fmt, _, got = L._read_columns(path, {"tesla": L._TESLA_COLUMNS, "bmw": L._BMW_COLUMNS})
        assert fmt == ("tesla" if sep == "," else "bmw")
        for name in cols:
            if name in header:
                np.testing.assert_array_equal(got[name], ref[:, header.index(name)], err_msg=name)
            else:
                assert got[name] is None


def test_streaming_parser_empty_fields_junk_and_ragged_rows(tmp_path, tesla_lines):
    """Blank fields -> NaN, junk text -> NaN, rows with another field count skipped (as np.genfromtxt did)."""
    lines = list(tesla_lines[:3000])
    lines[10] = ",".join(["", *lines[10].split(",")[1:]])  # empty Time
    lines[20] = lines[20].rsplit(",", 1)[0] + ","  # empty last field
    lines[30] = lines[30].replace(lines[30].split(",")[2], "abc", 1)  # junk speed
    lines[40] = lines[40] + ",7"  # one field too many
    lines[50] = "1,2"  # too few
    lines.insert(60, "")
    path = _write(tmp_path / "messy.csv", lines)
    ref = _genfromtxt(path.read_text(), ",")
    _, header, got = L._read_columns(path, {"tesla": L._TESLA_COLUMNS, "bmw": L._BMW_COLUMNS})
    for name in L._TESLA_COLUMNS:
        np.testing.assert_array_equal(got[name], ref[:, header.index(name)], err_msg=name)
    assert load_log(path).valid.mean() > 0.99


# ---------------------------------------------------------------------------- BOM, order
def test_utf8_bom_header_is_recognised(mirror, tmp_path, tesla):
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + (mirror / TESLA).read_bytes())
    _same(load_log(bom), tesla)
    gz = tmp_path / "bom.csv.gz"
    gz.write_bytes(gzip.compress(bom.read_bytes()))
    _same(load_log(gz), tesla)
    crlf = tmp_path / "crlf.csv"  # Windows line ends, BOM, no final newline
    crlf.write_bytes(b"\xef\xbb\xbf" + (mirror / TESLA).read_bytes().rstrip(b"\n").replace(b"\n", b"\r\n"))
    _same(load_log(crlf), tesla)


def test_shuffled_rows_are_sorted_by_time(tmp_path, tesla_lines, tesla):
    """Was: 'only 10 of 7429 samples are valid'. Now the same log as the ordered file."""
    body = tesla_lines[1:]
    perm = np.random.default_rng(0).permutation(len(body))
    log = load_log(_write(tmp_path / "shuffled.csv", [tesla_lines[0]] + [body[i] for i in perm]))
    _same(log, tesla)
    assert log.valid.all() and log.meta["rows_out_of_order"] > 1000


def test_repeated_time_stamps_keep_the_first_row(tmp_path, tesla_lines, tesla):
    body = tesla_lines[1:]
    dup = body[:5000] + [body[4999].split(",")[0] + ",0,99,99999,0"] + body[5000:]
    log = load_log(_write(tmp_path / "dup.csv", [tesla_lines[0], *dup]))
    _same(log, tesla)
    assert log.meta["duplicate_times_dropped"] == 1


# ---------------------------------------------------------------------------- time span / memory bounds
@pytest.mark.parametrize("stamp", ["1e7", "1e12"])
def test_stray_time_stamp_costs_one_sample(tmp_path, tesla_lines, tesla, stamp):
    """One row with Time=1e7 used to need > 6 GB (a 10 Hz grid up to 1e7 s); 1e12 crashed."""
    body = list(tesla_lines[1:])
    row = body[5000].split(",")
    body[5000] = ",".join([stamp, *row[1:]])
    with pytest.warns(UserWarning, match="left out of the grid"):
        log = load_log(_write(tmp_path / "stray.csv", [tesla_lines[0], *body]))
    assert len(log) == len(tesla) + 1  # the ordinary grid (the hole at 500 s is 0.2 s) + the stray sample
    assert log.meta["cut_gaps"] == 1 and log.meta["longest_cut_gap_s"] > 1e6
    assert not log.valid[-1] and log.valid[: len(tesla) - 10].all()
    assert log.t_s[-1] == pytest.approx(float(stamp), rel=1e-9)
    assert np.all(np.diff(log.t_s) > 0)
    np.testing.assert_array_equal(log.v_ms[:4990], tesla.v_ms[:4990])


def test_long_gap_is_cut_and_its_edges_flagged(tmp_path, tesla_lines, tesla):
    """A 10-minute pause in the real log: no grid inside it, the samples around the jump are invalid, the
    rest is the same drive; a CLI window by log time still works."""
    hdr, body = tesla_lines[0], tesla_lines[1:]
    shifted = []
    for i, ln in enumerate(body):
        f = ln.split(",")
        if i >= 5000:
            f[0] = f"{float(f[0]) + 600.0:.1f}"
        shifted.append(",".join(f))
    with pytest.warns(UserWarning, match="1 gap"):
        log = load_log(_write(tmp_path / "pause.csv", [hdr, *shifted]))
    assert len(log) == len(tesla)  # no samples for the 600 s pause
    jump = int(np.argmax(np.diff(log.t_s)))
    assert log.t_s[jump + 1] - log.t_s[jump] == pytest.approx(600.1, abs=1e-6)
    assert not log.valid[jump - 3 : jump + 4].any() and log.valid.sum() > len(log) - 20
    np.testing.assert_allclose(log.p_bat_w, tesla.p_bat_w, rtol=1e-9)  # grid times shifted by 600 s (rounding)
    assert log.slice_time(1000.0, 2000.0).duration_s == pytest.approx(tesla.duration_s - 500.0, abs=0.2)


def test_grid_size_is_bounded(mirror):
    with pytest.raises(ValueError, match="grid samples"):
        load_log(mirror / TESLA, rate_hz=1e5)  # 957 s at 100 kHz = 96 M samples


# ---------------------------------------------------------------------------- unreadable files
def test_truncated_and_corrupt_gzip_raise_value_error(mirror, tmp_path):
    raw = (mirror / BMW).read_bytes()
    trunc = tmp_path / "TripB02_truncated.csv.gz"
    trunc.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match="TripB02_truncated.csv.gz: the compressed file is corrupt or truncated"):
        load_log(trunc)
    bad = bytearray(raw)
    bad[len(raw) // 2 : len(raw) // 2 + 64] = b"\x00" * 64
    corrupt = tmp_path / "TripB02_corrupt.csv.gz"
    corrupt.write_bytes(bytes(bad))
    with pytest.raises(ValueError, match="TripB02_corrupt.csv.gz.*corrupt or truncated"):
        load_log(corrupt)


def test_folder_and_utf16_and_empty_logs(mirror, tmp_path, tesla_lines):
    with pytest.raises(ValueError, match="is a folder"):
        load_log(tmp_path)
    u16 = tmp_path / "u16.csv"
    u16.write_bytes("\n".join(tesla_lines[:100]).encode("utf-16"))
    with pytest.raises(ValueError, match="UTF-16"):
        load_log(u16)
    with pytest.raises(ValueError, match="no data rows"):
        load_log(_write(tmp_path / "header_only.csv", tesla_lines[:1]))


# ---------------------------------------------------------------------------- long logs: bounded estimation
def test_long_log_estimation_bounds_match_the_full_computation(tesla, monkeypatch):
    """The pieces used for very long logs (strided refinement subset, operator in pieces, fit in chunks) give
    the same answer as the full computation, here with the thresholds scaled down to the real Tesla log."""
    from vega_core.pino import estimate as E
    from vega_core.pino.baseline import fit_metrics, log_power
    from vega_core.pino.train import load_operator

    model = load_operator()
    theta = E.estimate_params(tesla, model=model).theta
    full_fit = fit_metrics(log_power(theta, tesla, 2.22), tesla.p_bat_w, tesla.valid)
    monkeypatch.setattr(E, "FIT_CHUNK", 2000)
    chunked = E.log_fit(theta, tesla, 2.22)
    for k in ("mae_w", "rmse_w", "r2"):
        assert chunked[k] == pytest.approx(full_fit[k], rel=1e-9)
    assert chunked["n"] == full_fit["n"]
    z_full = E.operator_estimate(model, tesla, 2.22)
    monkeypatch.setattr(E, "OPERATOR_MAX_LEN", 400)  # 957 s at 1 Hz -> 3 pieces
    assert np.abs(E.operator_estimate(model, tesla, 2.22) - z_full).max() < 0.1
    monkeypatch.setattr(E, "MAX_REFINE_SAMPLES", 3200)  # every 3rd sample
    est = E.estimate_params(tesla, model=model)
    assert est.extra["refine_samples"] <= 3200 and est.extra["refine_stride"] == 3
    ref = E.identifiable(theta, 2.22)
    for k, v in est.identifiable().items():
        assert v == pytest.approx(ref[k], rel=0.05, abs=50.0), k
    assert est.fit["r2"] > full_fit["r2"] - 0.005
