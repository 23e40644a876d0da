"""GPS synthesis: lever arm with the true attitude, noise statistics, offset/drift, outages."""
import numpy as np
import pytest

from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.geometry.rotations import rph_to_matrix
from threeline.core.simulation.flight import Turbulence, straight_line_flight
from threeline.core.simulation.gps import antenna_position_m, synthesize_gps

FRAME = LocalFrame(np.radians(48.93), np.radians(8.95), 250.0)
LEVER = (0.4, -0.2, -1.6)


@pytest.fixture(scope="module")
def flight():
    return straight_line_flight(FRAME, (-8000.0, 0.0), 80.0, 16000.0, 2300.0, 70.0, Turbulence(), seed=3,
                                roll_manoeuvre=10.0)


def test_antenna_uses_true_attitude_and_no_error_is_exact(flight):
    g = synthesize_gps(flight, LEVER, rate_hz=2.0, noise_m=(0, 0, 0))
    # independent: through the stored trajectory (roll/pitch/heading vs n) and R_n^m
    tr = flight.trajectory(g.time)
    R_b_m = FRAME.R_n_m(tr.lat, tr.lon) @ rph_to_matrix(tr.rph[:, 0], tr.rph[:, 1], tr.rph[:, 2])
    ant = FRAME.geodetic_to_m(tr.lat, tr.lon, tr.h) + R_b_m @ np.array(LEVER)
    assert np.max(np.abs(ant - g.true_pos_m)) < 1e-6
    assert np.max(np.abs(g.pos_m - g.true_pos_m)) == 0.0
    assert np.max(np.abs(FRAME.geodetic_to_m(g.lat, g.lon, g.h) - g.true_pos_m)) < 1e-6
    # the lever arm does move with the attitude (10 deg roll swing): not a constant shift
    d = g.true_pos_m - FRAME.geodetic_to_m(tr.lat, tr.lon, tr.h)
    assert np.ptp(d, axis=0).max() > 0.2
    assert np.allclose(g.time * 2.0, np.round(g.time * 2.0), atol=1e-6, rtol=0)


def test_noise_statistics_in_north_east_up(flight):
    sig = (0.02, 0.03, 0.05)
    g = synthesize_gps(flight, LEVER, rate_hz=20.0, noise_m=sig, seed=5)
    R_n_m = FRAME.R_n_m(g.true_lat, g.true_lon)
    ned = np.einsum("nji,nj->ni", R_n_m, g.pos_m - g.true_pos_m)
    neu = ned * np.array([1.0, 1.0, -1.0])
    assert g.time.size > 5000
    assert np.all(np.abs(neu.std(axis=0) / np.array(sig) - 1) < 0.05)
    assert np.all(np.abs(neu.mean(axis=0)) < 3 * np.array(sig) / np.sqrt(g.time.size))
    c = np.corrcoef(neu.T)
    assert np.max(np.abs(c - np.eye(3))) < 0.05
    assert np.allclose(g.sigma_n, 0.02) and np.allclose(g.sigma_u, 0.05)
    lag1 = np.mean(neu[1:] * neu[:-1], axis=0) / np.mean(neu ** 2, axis=0)
    assert np.all(np.abs(lag1) < 0.05)                              # white by default


def test_correlated_noise_option(flight):
    g = synthesize_gps(flight, LEVER, rate_hz=10.0, noise_m=(0.02, 0.02, 0.04), seed=6, noise_corr_time_s=2.0)
    n = g.noise_m
    lag = 20                                                        # one correlation time
    rho = np.mean(n[lag:] * n[:-lag], axis=0) / np.mean(n * n, axis=0)
    assert np.all(np.abs(rho - np.exp(-1)) < 0.15)


def test_offset_and_drift_in_m_frame(flight):
    off, drift = (0.3, -0.2, 0.5), (1e-3, 2e-3, -1e-3)
    g = synthesize_gps(flight, LEVER, noise_m=(0, 0, 0), offset_m=off, drift_m_s=drift, t_ref=302500.0)
    expect = np.array(off) + np.outer(g.time - 302500.0, drift)
    assert np.allclose(g.pos_m - g.true_pos_m, expect, atol=1e-9)
    assert np.allclose(g.error_m, expect, atol=1e-12)
    # docs/formats.md, section 3: X + d0 + d1 (t - t_ref) with d0 = -offset, d1 = -drift is the truth
    corrected = g.pos_m - np.array(off) - np.outer(g.time - 302500.0, drift)
    assert np.max(np.abs(corrected - g.true_pos_m)) < 1e-9


def test_outages_remove_epochs(flight):
    full = synthesize_gps(flight, LEVER, seed=1)
    outs = [(302450.0, 302460.0), (302500.25, 302530.0)]
    g = synthesize_gps(flight, LEVER, seed=1, outages=outs)
    for lo, hi in outs:
        assert not np.any((g.time >= lo) & (g.time < hi))
    assert full.time.size - g.time.size == 20 + 59          # 302450.0..302459.5, 302500.5..302529.5
    keep = np.isin(full.time, g.time)
    np.testing.assert_allclose(full.pos_m[keep], g.pos_m, rtol=0, atol=1e-8)   # same noise on the remaining epochs
    with pytest.raises(ValueError, match="outage"):
        synthesize_gps(flight, LEVER, outages=[(302460.0, 302450.0)])
    with pytest.raises(ValueError, match="fewer than two"):
        synthesize_gps(flight, LEVER, outages=[(flight.t_start, flight.t_end + 1)])


def test_deterministic_and_bad_input(flight):
    a = synthesize_gps(flight, LEVER, seed=2)
    b = synthesize_gps(flight, LEVER, seed=2)
    c = synthesize_gps(flight, LEVER, seed=3)
    np.testing.assert_allclose(a.pos_m, b.pos_m, rtol=0, atol=1e-8)
    assert np.max(np.abs(a.pos_m - c.pos_m)) > 1e-4
    with pytest.raises(ValueError, match="lever_arm"):
        synthesize_gps(flight, (0.0, 1.0))
    with pytest.raises(ValueError, match="noise_m"):
        synthesize_gps(flight, LEVER, noise_m=(0.1, -0.1, 0.1))
    with pytest.raises(ValueError, match="outside the flight"):
        synthesize_gps(flight, LEVER, t_start=flight.t_start - 10)


def test_written_gps_csv_reads_back(flight, tmp_path):
    from threeline.core.io.gps_io import read_gps, write_gps
    g = synthesize_gps(flight, LEVER, seed=4, t_start=flight.t_start, t_end=flight.t_start + 20.0)
    write_gps(tmp_path / "gps.csv", g.to_record())
    back = read_gps(tmp_path / "gps.csv")
    assert np.array_equal(back.time, g.time)
    assert np.max(np.abs(FRAME.geodetic_to_m(back.lat, back.lon, back.h) - g.pos_m)) < 1e-6
    assert np.allclose(back.sigmas, g.sigma_neu)
    assert np.max(np.abs(antenna_position_m(flight, g.time, LEVER) - g.true_pos_m)) == 0.0
