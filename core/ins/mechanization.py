"""Strapdown inertial mechanization in the Earth-fixed frame e (Wei and Schwarz 1990).

Paper section 3.1: "The mechanization of the INS angular rates and linear accelerations is
done in a geocentric earth fixed coordinate frame". State: position r^e (m, ECEF), velocity
v^e = dr^e/dt (m/s, relative to the Earth, components in e) and attitude C_b^e (quaternion
[w,x,y,z], documented body frame FRD). Differential equations (Wei and Schwarz 1990, eq. 1-3;
Jekeli 2001, eq. 4.93):

    r' = v
    v' = C_b^e f^b - 2 Omega_ie v + g^e(r)        (g^e: normal gravity, centrifugal included)
    C_b^e' = C_b^e Omega_ib - Omega_ie C_b^e

Discretization (Savage 1998, "Strapdown inertial navigation integration algorithm design"):

* coning: phi_k = dtheta_k + dtheta_{k-1} x dtheta_k / 12 (two-sample, previous interval);
* rotation + sculling of the velocity increment:
  dv'_k = dv_k + dtheta_k x dv_k / 2 + (dtheta_{k-1} x dv_k + dv_{k-1} x dtheta_k) / 12;
* attitude: C_b^e(t_k) = Rz(-w_e (t_k - t_0)) C_b^e(t_0) prod_{j<=k} exp(phi_j).
  The e-frame attitude recursion does not depend on position or velocity, and the body
  part is an associative product of rotations: it is evaluated for all epochs at once by a
  blocked prefix product of quaternions (:func:`cumulative_quaternion_product`);
* specific force in e: dv_f,k = Rz(-w_e (tau_{k-1} + tau_k)/2) C_b^e(t_0) P_{k-1} dv'_k;
* Coriolis solved exactly (Omega_ie is constant, exp(-2 Omega_ie t) = Rz(-2 w_e t)):
  v_k = Rz(-2 w_e tau_k) [v_0 + sum_j Rz(2 w_e tau_mid,j) (dv_f,j + g_j dt_j)];
* gravity at the interval midpoints by a predictor-corrector inside blocks (it is the only
  coupling of v and r), evaluated every ``gravity_stride`` intervals and interpolated;
* position by the trapezoidal rule r_k = r_{k-1} + (v_{k-1} + v_k) dt_k / 2.

Units: rad, m, s. Time stamps GPS seconds.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geodesy.ellipsoid import OMEGA_E, ecef_to_geodetic, ned_to_ecef_matrix
from ..geodesy.gravity import gravity_ecef
from ..geometry.rotations import (matrix_to_quaternion, matrix_to_rph, quaternion_to_matrix,
                         rotation_vector_to_quaternion)
from ..geometry.trajectory import Trajectory

OMEGA_IE = np.array([0.0, 0.0, OMEGA_E])
_SMALL_SCAN = 512


# -- quaternion helpers -------------------------------------------------------------------
def cross(a, b):
    """a x b for (...,3) arrays (np.cross is several times slower on long arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def quat_rotate(q, v):
    """Rotate vectors v (...,3) by unit quaternions q (...,4): C(q) v."""
    q = np.asarray(q, float)
    v = np.asarray(v, float)
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * cross(u, v)
    return v + w * t + cross(u, t)


def qmul(a, b):
    """Hamilton product a * b of quaternion arrays (...,4) (faster than the generic
    rotations.quaternion_multiply on short arrays: no moveaxis/stack)."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bw - ax * bx - ay * by - az * bz
    out[..., 1] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 2] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def _hillis_steele(q):
    """Inclusive prefix product along axis 0 (log2 n vectorized steps)."""
    p = np.array(q, float, copy=True)
    d = 1
    n = p.shape[0]
    while d < n:
        p[d:] = qmul(p[:-d], p[d:])
        d *= 2
    return p


def _qmul_c(a, b, out=None):
    """Hamilton product of component-major quaternions (4, ...) (contiguous components)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    if out is None:
        out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw
    out[0], out[1], out[2] = w, x, y
    return out


def cumulative_quaternion_product(q):
    """Prefix products P_k = q_0 q_1 ... q_k (Hamilton, later rotations on the right) of
    unit quaternions q (N,4), as needed for C_b(t_k)^b(t_0) = prod exp(phi_j).

    Short arrays use a Hillis-Steele scan; long ones are blocked: sequential products
    across B ~ sqrt(N) columns (each step vectorized over the N/B blocks, components
    stored contiguously), a scan of the block totals, and one product to chain the
    blocks. Work O(N), Python steps O(sqrt N).
    """
    q = np.asarray(q, float).reshape(-1, 4)
    n = q.shape[0]
    if n <= _SMALL_SCAN:
        return _hillis_steele(q)
    b = int(np.ceil(np.sqrt(n)))
    nb = -(-n // b)
    pad = np.zeros((nb * b, 4))
    pad[:, 0] = 1.0
    pad[:n] = q
    blocks = np.ascontiguousarray(pad.reshape(nb, b, 4).transpose(2, 1, 0))   # (4, b, nb)
    for j in range(1, b):
        _qmul_c(blocks[:, j - 1], blocks[:, j], blocks[:, j])
    totals = cumulative_quaternion_product(blocks[:, -1].T)                   # (nb, 4)
    carry = np.vstack([[1.0, 0.0, 0.0, 0.0], totals[:-1]]).T                  # (4, nb)
    out = _qmul_c(carry[:, None, :], blocks)                                  # (4, b, nb)
    out = out.transpose(2, 1, 0).reshape(-1, 4)[:n]
    return out / np.linalg.norm(out, axis=1, keepdims=True)


# -- inputs ---------------------------------------------------------------------------------
def increments_from_imu(imu):
    """(time (N,), dtheta (N,3) rad, dv (N,3) m/s) of an ImuRecord in either documented form.

    Row k holds the increments over (time[k-1], time[k]]; row 0 is zero (the first row
    only starts the record, docs/formats.md, section 5). Rate samples are integrated by the
    trapezoidal rule, which is what increments of linearly varying rates are.
    """
    t = np.asarray(imu.time, float)
    if t.size < 2:
        raise ValueError("an IMU record needs at least two rows")
    if np.any(np.diff(t) <= 0):
        raise ValueError("IMU times must increase strictly")
    g, a = np.asarray(imu.gyro, float), np.asarray(imu.accel, float)
    if imu.kind == "increments":
        dth, dv = g.copy(), a.copy()
    elif imu.kind == "rates":
        dt = np.diff(t)[:, None]
        dth = np.vstack([np.zeros((1, 3)), 0.5 * (g[1:] + g[:-1]) * dt])
        dv = np.vstack([np.zeros((1, 3)), 0.5 * (a[1:] + a[:-1]) * dt])
    else:
        raise ValueError(f"unknown IMU kind {imu.kind!r}")
    dth[0] = 0.0
    dv[0] = 0.0
    return t, dth, dv


def _cross_c(a, b):
    """Cross products of component-major vectors (3, N)."""
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def coning_sculling(dtheta, dv):
    """Coning-corrected rotation vectors phi (N,3) and rotation + sculling corrected
    velocity increments dv' (N,3) (Savage 1998, two-sample with the previous interval).

    Row 0 is the record start; row 1 has no predecessor, its corrections use its own
    increments (no coning/sculling term, only the rotation term).
    """
    th = np.ascontiguousarray(np.asarray(dtheta, float).T)
    vv = np.ascontiguousarray(np.asarray(dv, float).T)
    pt = np.empty_like(th)
    pv = np.empty_like(vv)
    pt[:, 1:], pv[:, 1:] = th[:, :-1], vv[:, :-1]
    pt[:, 0], pv[:, 0] = th[:, 0], vv[:, 0]
    if th.shape[1] > 1:
        pt[:, 1], pv[:, 1] = th[:, 1], vv[:, 1]
    phi = th + _cross_c(pt, th) / 12.0
    dvc = vv + 0.5 * _cross_c(th, vv) + (_cross_c(pt, vv) + _cross_c(pv, th)) / 12.0
    return phi.T, dvc.T


def compensate(time, phi, dvc, gyro_bias=None, accel_bias=None, gyro_scale=None,
               accel_scale=None, dtheta=None, dv=None):
    """Sensor error compensation of corrected increments (rows 1..N):
    phi - b_g dt - s_g * dtheta, dv' - b_a dt - s_a * dv (biases in rad/s, m/s^2 in b,
    scale factors dimensionless). Arrays of biases (N,3) per row are accepted."""
    dt = np.diff(np.asarray(time, float), prepend=time[0])[:, None]
    phi = np.array(phi, float, copy=True)
    dvc = np.array(dvc, float, copy=True)
    if gyro_bias is not None:
        phi -= np.asarray(gyro_bias, float) * dt
    if accel_bias is not None:
        dvc -= np.asarray(accel_bias, float) * dt
    if gyro_scale is not None:
        phi -= np.asarray(gyro_scale, float) * (phi if dtheta is None else dtheta)
    if accel_scale is not None:
        dvc -= np.asarray(accel_scale, float) * (dvc if dv is None else dv)
    return phi, dvc


# -- state and solution ---------------------------------------------------------------------
@dataclass
class NavState:
    """Navigation state at ``time``: r (3,) ECEF m, v (3,) m/s in e, q (4,) of C_b^e."""

    time: float
    r: np.ndarray
    v: np.ndarray
    q: np.ndarray

    def __post_init__(self):
        self.time = float(self.time)
        self.r = np.asarray(self.r, float).reshape(3)
        self.v = np.asarray(self.v, float).reshape(3)
        q = np.asarray(self.q, float).reshape(4)
        self.q = q / np.linalg.norm(q)

    @property
    def R_b_e(self):
        return quaternion_to_matrix(self.q)

    @classmethod
    def from_geodetic(cls, time, lat, lon, h, v_ned, rph):
        """State from geodetic position (rad, m), NED velocity and roll/pitch/heading (rad)."""
        from ..geodesy.ellipsoid import geodetic_to_ecef
        from ..geometry.rotations import rph_to_matrix
        R_n_e = ned_to_ecef_matrix(lat, lon)
        return cls(time, geodetic_to_ecef(lat, lon, h), R_n_e @ np.asarray(v_ned, float),
                   matrix_to_quaternion(R_n_e @ rph_to_matrix(*rph)))


@dataclass
class NavSolution:
    """Navigation solution at epochs ``time`` (N,): r (N,3) ECEF, v (N,3) in e, q (N,4) of
    C_b^e; ``sigmas``: documented sigma_* columns (SI units) or empty."""

    time: np.ndarray
    r: np.ndarray
    v: np.ndarray
    q: np.ndarray
    sigmas: dict = field(default_factory=dict)

    def __len__(self):
        return self.time.size

    def state(self, i) -> NavState:
        return NavState(self.time[i], self.r[i], self.v[i], self.q[i])

    @property
    def R_b_e(self):
        return quaternion_to_matrix(self.q)

    def geodetic(self):
        """(lat, lon, h) of the positions."""
        return ecef_to_geodetic(self.r)

    def to_trajectory(self) -> Trajectory:
        """Trajectory of the IMU centre (docs/formats.md, section 5): lat, lon, h, v_ned = R_e^n v^e, roll/pitch/heading
        of R_b^n = R_e^n C_b^e."""
        lat, lon, h = ecef_to_geodetic(self.r)
        R_n_e = ned_to_ecef_matrix(lat, lon)
        R_e_n = np.swapaxes(R_n_e, -1, -2)
        v_ned = np.einsum("nij,nj->ni", R_e_n, self.v)
        rph = np.stack(matrix_to_rph(R_e_n @ quaternion_to_matrix(self.q)), axis=-1)
        return Trajectory(self.time, lat, lon, h, v_ned, rph, dict(self.sigmas))


# -- the mechanization ----------------------------------------------------------------------
def attitude(q0, tau, phi):
    """C_b^e quaternions q (M+1,4) at epochs tau (M+1,) (s since the first epoch) from the
    initial q0 and the compensated rotation vectors phi (M,3) of the intervals; also
    Q (M+1,4) = q0 prod exp(phi_j), the attitude relative to e frozen at t_0."""
    qs = np.empty((phi.shape[0] + 1, 4))
    qs[0] = q0
    qs[1:] = rotation_vector_to_quaternion(phi)
    Q = cumulative_quaternion_product(qs)
    # Rz(-w_e tau) Q: product with a z-axis quaternion (cz, 0, 0, sz), written out
    a = -0.5 * OMEGA_E * np.asarray(tau, float)
    cz, sz = np.cos(a), np.sin(a)
    q = np.empty_like(Q)
    q[:, 0] = cz * Q[:, 0] - sz * Q[:, 3]
    q[:, 1] = cz * Q[:, 1] - sz * Q[:, 2]
    q[:, 2] = cz * Q[:, 2] + sz * Q[:, 1]
    q[:, 3] = cz * Q[:, 3] + sz * Q[:, 0]
    return q, Q


def specific_force_increments(q0, tau, Q, dvc):
    """Velocity increments of the specific force in e, dv_f (M,3), over each interval:
    Rz(-w_e tau_mid) Q_{k-1} dv'_k (Earth rotation at the interval midpoint), Q from
    :func:`attitude` (``q0`` is kept for the signature; Q already holds it)."""
    Qc = np.ascontiguousarray(Q[:-1].T)
    vc = np.ascontiguousarray(np.asarray(dvc, float).T)
    t = 2.0 * _cross_c(Qc[1:], vc)
    u = vc + Qc[0] * t + _cross_c(Qc[1:], t)
    ang = -OMEGA_E * 0.5 * (tau[1:] + tau[:-1])
    c, s_ = np.cos(ang), np.sin(ang)
    out = np.empty((vc.shape[1], 3))
    out[:, 0] = c * u[0] - s_ * u[1]
    out[:, 1] = s_ * u[0] + c * u[1]
    out[:, 2] = u[2]
    return out


def _gravity_at(r_mid, stride, model=None):
    """Gravity (M,3) in e at positions r_mid (M,3), evaluated every ``stride`` points and
    interpolated linearly (gravity varies by ~3e-6 s^-2 per metre). ``model(lat, lon, h)``
    -> (K,3) in e; default WGS84 normal gravity (docs/formats.md, section 3)."""
    model = model or gravity_ecef
    m = r_mid.shape[0]
    if stride <= 1 or m <= 2:
        lat, lon, h = ecef_to_geodetic(r_mid)
        return model(lat, lon, h)
    idx = np.unique(np.r_[np.arange(0, m, stride), m - 1])
    lat, lon, h = ecef_to_geodetic(r_mid[idx])
    g = model(lat, lon, h)
    x = np.arange(m)
    return np.column_stack([np.interp(x, idx, g[:, k]) for k in range(3)])


def velocity_position(r0, v0, tau, dvf, iterations=2, gravity_stride=8, g_hint=None, gravity=None):
    """Velocities and positions (M+1,3) at epochs tau from r0, v0 and the specific-force
    increments dvf (M,3): Coriolis exact (rotation about z), gravity at the interval
    midpoints by a predictor (gravity at r0, or ``g_hint`` (M,3)) and ``iterations``
    corrector passes. ``gravity``: optional model(lat, lon, h) -> g^e (see _gravity_at).
    Returns (v, r, g)."""
    r0 = np.asarray(r0, float)
    v0 = np.asarray(v0, float)
    tau = np.asarray(tau, float) - tau[0]
    dt = np.diff(tau)
    m = dt.size
    a2 = 2.0 * OMEGA_E * 0.5 * (tau[1:] + tau[:-1])
    cm, sm = np.cos(a2), np.sin(a2)                 # Rz(+2 w tau_mid)
    ce, se = np.cos(2.0 * OMEGA_E * tau), np.sin(2.0 * OMEGA_E * tau)   # Rz(-2 w tau)
    fx, fy, fz = dvf[:, 0], dvf[:, 1], dvf[:, 2]
    base_x, base_y = cm * fx - sm * fy, sm * fx + cm * fy
    if g_hint is None:
        g = np.broadcast_to(_gravity_at(r0[None, :], 1, gravity)[0], (m, 3))
    else:
        g = g_hint
    v = np.empty((m + 1, 3))
    r = np.empty((m + 1, 3))
    for it in range(iterations + 1):
        gx, gy, gz = g[:, 0] * dt, g[:, 1] * dt, g[:, 2] * dt
        sx = np.concatenate([[v0[0]], v0[0] + np.cumsum(base_x + cm * gx - sm * gy)])
        sy = np.concatenate([[v0[1]], v0[1] + np.cumsum(base_y + sm * gx + cm * gy)])
        sz = np.concatenate([[v0[2]], v0[2] + np.cumsum(fz + gz)])
        v[:, 0] = ce * sx + se * sy
        v[:, 1] = -se * sx + ce * sy
        v[:, 2] = sz
        r[0] = r0
        np.cumsum(0.5 * (v[1:] + v[:-1]) * dt[:, None], axis=0, out=r[1:])
        r[1:] += r0
        if it < iterations:
            g = _gravity_at(0.5 * (r[1:] + r[:-1]), gravity_stride, gravity)
    return v, r, g


def propagate(state: NavState, time, phi, dvc, iterations=2, gravity_stride=8):
    """Free-inertial propagation from ``state`` over epochs ``time`` (M+1,), time[0] =
    state.time, with compensated increments phi, dvc (M,3) of the intervals.
    Returns (q (M+1,4), v (M+1,3), r (M+1,3), dvf (M,3), g (M,3))."""
    tau = np.asarray(time, float) - state.time
    q, P = attitude(state.q, tau, phi)
    dvf = specific_force_increments(state.q, tau, P, dvc)
    v, r, g = velocity_position(state.r, state.v, tau, dvf, iterations, gravity_stride)
    return q, v, r, dvf, g


def propagate_backward(state: NavState, time, phi, dvc, iterations=2, gravity_stride=16):
    """Free-inertial propagation *backward* in time from ``state`` at time[-1] to the
    epochs ``time`` (M+1,) (increasing, time[-1] = state.time), with the compensated
    increments phi, dvc (M,3) of the intervals (row j over (time[j], time[j+1]]).

    Time reversal of the e-frame equations: with s = -t the attitude, velocity and
    position equations keep their form for the rotation increments exp(-phi_j) taken in
    reverse order and the velocity increments -C_b(t_{j+1})^-1 C_b(t_j) dvc_j (the
    sculled increment is referred to the body frame at the interval's end, which starts
    the reversed interval); the Earth rotation, Coriolis and gravity terms are the exact
    solutions of :func:`attitude` / :func:`velocity_position` at negative tau. Returns
    (q, v, r) (M+1, .) at ``time`` (increasing order)."""
    time = np.asarray(time, float)
    phi = np.asarray(phi, float)
    dvc_end = quat_rotate(rotation_vector_to_quaternion(-phi), np.asarray(dvc, float))
    q, v, r, _, _ = propagate(state, time[::-1], -phi[::-1], -dvc_end[::-1], iterations, gravity_stride)
    return q[::-1], v[::-1], r[::-1]


def mechanize(time, dtheta, dv, state0: NavState, gyro_bias=None, accel_bias=None,
              gyro_scale=None, accel_scale=None, block=10000, iterations=2, gravity_stride=16,
              gravity=None):
    """Free-inertial mechanization of a whole record: raw increments dtheta, dv (N,3)
    (row k over (time[k-1], time[k]], row 0 ignored) from ``state0`` at time[0].
    Sensor errors are compensated (see :func:`compensate`). The attitude and the
    specific force of all epochs are computed at once; velocity and position in blocks of
    ``block`` epochs (gravity predictor-corrector); ``gravity``: optional model
    (lat, lon, h) -> g^e, default normal gravity. Returns a :class:`NavSolution`.
    """
    time = np.asarray(time, float)
    if abs(time[0] - state0.time) > 1e-9:
        raise ValueError(f"state0.time {state0.time} is not the first IMU time {time[0]}")
    phi, dvc = coning_sculling(dtheta, dv)
    phi, dvc = compensate(time, phi, dvc, gyro_bias, accel_bias, gyro_scale, accel_scale,
                          dtheta, dv)
    tau = time - time[0]
    q, P = attitude(state0.q, tau, phi[1:])
    dvf = specific_force_increments(state0.q, tau, P, dvc[1:])
    n = time.size
    v = np.empty((n, 3))
    r = np.empty((n, 3))
    v[0], r[0] = state0.v, state0.r
    for a in range(0, n - 1, block):
        b = min(a + block, n - 1)
        vb, rb, _ = velocity_position(r[a], v[a], tau[a:b + 1], dvf[a:b], iterations,
                                      gravity_stride, gravity=gravity)
        v[a + 1:b + 1], r[a + 1:b + 1] = vb[1:], rb[1:]
    return NavSolution(time, r, v, q)
