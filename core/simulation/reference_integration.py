"""Independent reference integration of IMU increments (a check, not a mechanization).

Proves that synthesized increments are consistent with their true flight: starting from
the true state, integrating the error-free increments must reproduce the trajectory.
Deliberately unlike an Earth-fixed production mechanization (Wei & Schwarz 1990), the
integration runs in the *inertial* frame i (coincident with e at ``times[0]``, e turning
about z at OMEGA_E: r_i = Rz(OMEGA_E tau) r_e), where no Coriolis term exists:

    dR_b^i/dt = R_b^i [omega_ib^b x],   d^2 r_i / dt^2 = R_b^i f^b + G_i(r_i),
    G_i = R_e^i (g_e(r_e) + Omega_ie Omega_ie r_e)      (gravitation = gravity + centrifugal)

Gravitation depends on the unknown position only weakly (gradient 3e-6 s^-2), so the
translational equation is solved by Picard iteration over the whole record: position
guess -> gravitation on all epochs (vectorized) -> double integration -> new guess, until
the position changes by less than ``tol_m`` (contraction about 3e-6 T^2 / 2 per pass).

Two integrators:

- :func:`integrate_spline` (high order): cumulative increments are samples of the
  smooth functions Theta(t) = int omega dt and V(t) = int f dt; degree-5 interpolating
  splines of them give omega(t), f(t) as derivatives; the attitude quaternion ODE is
  solved by scipy's DOP853 (rtol 1e-12) and R_b^i f is double-integrated exactly on a
  degree-5 spline through half-interval nodes.
- :func:`integrate_increments` (classical, 2nd order at the IMU rate): per interval the
  rotation vector with two-sample coning correction phi_k = dtheta_k +
  dtheta_{k-1} x dtheta_k / 12, composed by a parallel prefix product of quaternions;
  velocity increment with rotation compensation dtheta x dv / 2 and two-sample sculling
  (dtheta_{k-1} x dv_k + dv_{k-1} x dtheta_k) / 12 (Savage 1998, "Strapdown inertial
  navigation integration algorithm design", J. Guidance Control Dyn. 21(1) and 21(2));
  gravitation and position by the trapezoid rule.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import make_interp_spline

from ..geodesy.ellipsoid import OMEGA_E, ecef_to_geodetic
from ..geodesy.gravity import gravity_ecef
from ..geometry.rotations import (matrix_to_quaternion, quaternion_multiply, quaternion_to_matrix,
                         rotation_angle, rotation_vector_to_quaternion, rz)

_WZ = np.array([0.0, 0.0, OMEGA_E])


@dataclass
class ReferenceSolution:
    """Integrated state at ``time``: ``pos_e``, ``vel_e`` (N,3) ECEF m, m/s; ``R_b_e``
    (N,3,3); ``iterations``: Picard passes used; ``last_change_m``: position change of
    the last pass."""

    time: np.ndarray
    pos_e: np.ndarray
    vel_e: np.ndarray
    R_b_e: np.ndarray
    iterations: int
    last_change_m: float


def _R_e_i(tau):
    return rz(OMEGA_E * np.asarray(tau, float))


def gravitation_inertial(r_i, tau):
    """G_i (N,3) m/s^2 at inertial positions r_i (N,3), tau = t - t0 (s)."""
    R = _R_e_i(tau)
    r_e = np.einsum("nji,nj->ni", R, r_i)
    lat, lon, h = ecef_to_geodetic(r_e)
    G_e = gravity_ecef(lat, lon, h) + np.cross(_WZ, np.cross(_WZ, r_e))
    return np.einsum("nij,nj->ni", R, G_e)


def _initial_inertial(pos_e0, vel_e0):
    r0 = np.asarray(pos_e0, float).reshape(3)
    v0 = np.asarray(vel_e0, float).reshape(3) + np.cross(_WZ, r0)
    return r0, v0


def _to_earth(tau, r_i, v_i, R_b_i, iterations, change, time):
    R = _R_e_i(tau)
    pos_e = np.einsum("nji,nj->ni", R, r_i)
    vel_e = np.einsum("nji,nj->ni", R, v_i) - np.cross(_WZ, pos_e)
    return ReferenceSolution(time, pos_e, vel_e, np.swapaxes(R, -1, -2) @ R_b_i, iterations, change)


def _check(times, dtheta, dv):
    times = np.asarray(times, float)
    dtheta = np.asarray(dtheta, float).reshape(-1, 3)
    dv = np.asarray(dv, float).reshape(-1, 3)
    if not (times.size == dtheta.shape[0] == dv.shape[0]) or times.size < 8:
        raise ValueError("times, dtheta and dv must have the same length (>= 8)")
    if np.any(np.diff(times) <= 0):
        raise ValueError("times must increase strictly")
    return times, dtheta, dv


def integrate_spline(times, dtheta, dv, pos_e0, vel_e0, R_b_e0, tol_m=1e-7, max_iter=12):
    """High-order reference solution at ``times`` from increments (row k over
    (t_{k-1}, t_k], row 0 ignored) and the true initial state at times[0]."""
    times, dtheta, dv = _check(times, dtheta, dv)
    tau = times - times[0]
    th_cum = np.vstack([np.zeros(3), np.cumsum(dtheta[1:], axis=0)])
    v_cum = np.vstack([np.zeros(3), np.cumsum(dv[1:], axis=0)])
    w_spl = make_interp_spline(tau, th_cum, k=5).derivative()
    f_spl = make_interp_spline(tau, v_cum, k=5).derivative()

    def rhs(t, q):
        w = w_spl(t)
        return 0.5 * quaternion_multiply(q, np.array([0.0, w[0], w[1], w[2]]))

    q0 = matrix_to_quaternion(np.asarray(R_b_e0, float))   # i = e at t0
    sol = solve_ivp(rhs, (tau[0], tau[-1]), q0, method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
    if not sol.success:
        raise RuntimeError(f"attitude integration failed: {sol.message}")
    # half-interval nodes for the translational integrals
    tn = np.sort(np.concatenate([tau, 0.5 * (tau[1:] + tau[:-1])]))
    R_b_i_n = quaternion_to_matrix(sol.sol(tn).T)
    F_n = np.einsum("nij,nj->ni", R_b_i_n, f_spl(tn))
    r0, v0 = _initial_inertial(pos_e0, vel_e0)
    r_guess = r0 + np.outer(tn, v0)
    change = np.inf
    it = 0
    while it < max_iter and change > tol_m:
        it += 1
        a = F_n + gravitation_inertial(r_guess, tn)
        v_spl = make_interp_spline(tn, a, k=5).antiderivative()
        r_spl = v_spl.antiderivative()
        r_new = r0 + np.outer(tn, v0) + r_spl(tn)
        change = float(np.max(np.linalg.norm(r_new - r_guess, axis=1)))
        r_guess = r_new
    r_i = r0 + np.outer(tau, v0) + r_spl(tau)
    v_i = v0 + v_spl(tau)
    R_b_i = quaternion_to_matrix(sol.sol(tau).T)
    return _to_earth(tau, r_i, v_i, R_b_i, it, change, times)


def prefix_quaternion_product(dq):
    """Running products Q_k = dq_0 * dq_1 * ... * dq_k (Hamilton), by a log2(N)-pass
    parallel (Hillis-Steele) scan; renormalized each pass."""
    q = np.array(dq, float)
    n = q.shape[0]
    step = 1
    while step < n:
        q[step:] = quaternion_multiply(q[:-step], q[step:])
        q[step:] /= np.linalg.norm(q[step:], axis=1, keepdims=True)
        step *= 2
    return q


def integrate_increments(times, dtheta, dv, pos_e0, vel_e0, R_b_e0, tol_m=1e-7, max_iter=12):
    """Classical second-order strapdown integration in the inertial frame at the IMU
    rate (see module docstring); same inputs and result as :func:`integrate_spline`."""
    times, dtheta, dv = _check(times, dtheta, dv)
    tau = times - times[0]
    dt = np.diff(tau)[:, None]
    dth, dvb = dtheta[1:], dv[1:]
    prev_th = np.vstack([dth[:1], dth[:-1]])       # first interval: use itself (no coning)
    prev_dv = np.vstack([dvb[:1], dvb[:-1]])
    phi = dth + np.cross(prev_th, dth) / 12.0
    phi[0] = dth[0]
    q0 = matrix_to_quaternion(np.asarray(R_b_e0, float))
    dq = np.vstack([q0[None, :], rotation_vector_to_quaternion(phi)])
    q = prefix_quaternion_product(dq)
    R_b_i = quaternion_to_matrix(q)
    scul = (np.cross(prev_th, dvb) + np.cross(prev_dv, dth)) / 12.0
    scul[0] = 0.0
    dv_b = dvb + 0.5 * np.cross(dth, dvb) + scul
    dv_i = np.einsum("nij,nj->ni", R_b_i[:-1], dv_b)
    r0, v0 = _initial_inertial(pos_e0, vel_e0)
    r_guess = r0 + np.outer(tau, v0)
    change = np.inf
    it = 0
    while it < max_iter and change > tol_m:
        it += 1
        G = gravitation_inertial(r_guess, tau)
        dvk = dv_i + 0.5 * (G[1:] + G[:-1]) * dt
        v_i = v0 + np.vstack([np.zeros(3), np.cumsum(dvk, axis=0)])
        r_new = r0 + np.vstack([np.zeros(3), np.cumsum(0.5 * (v_i[1:] + v_i[:-1]) * dt, axis=0)])
        change = float(np.max(np.linalg.norm(r_new - r_guess, axis=1)))
        r_guess = r_new
    return _to_earth(tau, r_guess, v_i, R_b_i, it, change, times)


def compare(solution: ReferenceSolution, flight):
    """Errors of a reference solution against the flight's truth at its epochs:
    dict of max position error (m), max velocity error (m/s), max attitude error (rad,
    angle of R_true^T R_ref) and their final values."""
    st = flight.state(solution.time)
    dp = np.linalg.norm(solution.pos_e - st.pos_e, axis=1)
    dvel = np.linalg.norm(solution.vel_e - st.vel_e, axis=1)
    dR = np.swapaxes(st.R_b_e, -1, -2) @ solution.R_b_e
    skew = 0.5 * np.stack([dR[:, 2, 1] - dR[:, 1, 2], dR[:, 0, 2] - dR[:, 2, 0], dR[:, 1, 0] - dR[:, 0, 1]], axis=1)
    ang = rotation_angle(dR)
    return {"pos_max_m": float(dp.max()), "pos_final_m": float(dp[-1]),
            "vel_max_m_s": float(dvel.max()), "vel_final_m_s": float(dvel[-1]),
            "att_max_rad": float(ang.max()), "att_final_rad": float(ang[-1]),
            "att_error_vec": skew}
