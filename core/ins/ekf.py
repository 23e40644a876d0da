"""Loosely coupled GPS/INS integration: error-state Kalman filter in e + RTS smoother.

The paper's section 2.2 ("the INS error model, which is estimated by the Kalman filter
usually includes navigation errors (attitude, position, velocity) and correlated sensor
noise terms (gyro drift, accelerometer biases)"). Error states (estimate minus truth,
closed loop: every update is fed back into the mechanization and the state reset to 0):

    x = [dr^e (3), dv^e (3), psi^e (3), db_g (3), db_a (3), (ds_g (3), ds_a (3)), (dd (3))]

psi: attitude error, C_b^e(est) = (I + [psi x]) C_b^e(true); db_g, db_a: errors of the
compensated gyro (rad/s) and accelerometer (m/s^2) outputs; ds_*: scale factor errors;
dd: GPS position offset (long-baseline DGPS bias, random walk). Dynamics (Groves 2013,
eq. 14.48 in e; Jekeli 2001, eq. 10.97):

    dr'   = dv
    dv'   = Gamma dr - 2 Omega_ie dv - [f^e x] psi + C_b^e (db_a + diag(f^b) ds_a) + C w_a
    psi'  = -Omega_ie psi + C_b^e (db_g + diag(w^b) ds_g) + C w_g
    db'   = -db / tau + w_b   (first-order Gauss-Markov; tau = None: random constant)

Gamma = d g^e / d r^e of normal gravity (point mass + centrifugal, J2 terms neglected in
the gradient only). Measurement: antenna position in e,
``y = r_est + C_est a_gps (+ d_est) - r_gps = dr - [(C a_gps) x] psi (+ dd) - noise``,
with the lever arm applied rigorously. Gross errors are rejected by the chi-square test
of the normalized innovation squared (3 degrees of freedom) and reported.

Covariance propagation runs at "nodes": every ``node_interval_s`` and at the IMU epoch
nearest each GPS epoch; between nodes the mechanization runs vectorized
(:func:`.mechanization.propagate`) and the transition is accumulated to second order
(Phi = I + F dt + (F dt)^2 / 2 with F at the segment midpoint). States are scaled by
their a priori sigmas inside the filter (condition numbers of 1e20 otherwise).

Smoother: Rauch-Tung-Striebel for the closed-loop error state. With x_k|k = 0 after every
reset, the smoothed error at node k relative to the corrected (post-update) nominal is
``xs_k = A_k (xhat_{k+1} + xs_{k+1})``, ``A_k = P_k|k Phi_k^T P_{k+1|k}^-1``,
``Ps_k = P_k|k + A_k (Ps_{k+1} - P_{k+1|k}) A_k^T``, where xhat_{k+1} is the correction
fed back at node k+1 (zero without a measurement). Between nodes the smoothed correction
is interpolated linearly in time (from xs_k at the start to xhat_{k+1} + xs_{k+1}
relative to the propagated nominal at the end).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geodesy.ellipsoid import GM, OMEGA_E, ecef_to_geodetic, ned_to_ecef_matrix
from ..geometry.rotations import quaternion_to_matrix, rotation_vector_to_quaternion, skew
from ..progress import Progress
from .imu_models import ImuErrorModel  # noqa: F401  (re-exported: the filter's model)
from .mechanization import (OMEGA_IE, NavSolution, NavState, coning_sculling, compensate,
                            propagate, propagate_backward, qmul as quaternion_multiply)

CHI2_3DOF = {0.99: 11.345, 0.999: 16.266, 0.9999: 21.108, 0.99999: 25.902}
FREE_MARGIN_S = 10.0     # nodes farther than this from any GPS epoch use the free-inertial interval


@dataclass
class FilterOptions:
    """Options of :func:`run_ekf`.

    ``scale_factors``: estimate gyro/accel scale factors; ``gps_offset``: estimate a GPS
    position offset (random walk of ``gps_offset_rw`` m/sqrt(s), a priori sigma
    ``gps_offset_sigma`` m); ``gps_sigma``: default antenna sigma (north, east, up) m
    when the record has none; ``node_interval_s``: covariance propagation step;
    ``chi2``: innovation test threshold (3 dof); ``max_rejections``: after this many
    consecutive rejections the filter, not the GPS, is taken to be wrong: the position and
    velocity covariance is inflated to the innovation and the epoch accepted (reported
    in ``EkfResult.reinitialized``); ``smoother``: run RTS; ``free_node_interval_s``:
    the node interval where no GPS epoch lies within 10 s (free inertial: the error
    dynamics change on the Schuler time scale, and hours of record stay small);
    ``init_sigma``: a priori sigmas of position (m), velocity (m/s), roll, pitch,
    heading (rad)."""

    scale_factors: bool = False
    gps_offset: bool = False
    gps_offset_sigma: float = 0.5
    gps_offset_rw: float = 1e-3
    gps_sigma: tuple = (0.02, 0.02, 0.04)
    node_interval_s: float = 0.1
    free_node_interval_s: float = 1.0
    chi2: float = CHI2_3DOF[0.9999]
    max_rejections: int = 6
    smoother: bool = True
    init_sigma: dict = field(default_factory=lambda: {
        "position": 0.1, "velocity": 0.1, "roll": np.radians(1.0), "pitch": np.radians(1.0),
        "heading": np.radians(5.0)})


@dataclass
class SensorErrors:
    """Estimated sensor errors at the filter nodes: ``time`` (K,), ``gyro_bias`` (K,3)
    rad/s, ``accel_bias`` (K,3) m/s^2, optional ``gyro_scale``/``accel_scale`` (K,3),
    ``gps_offset`` (K,3) m in e, and their sigmas (same keys + '_sigma')."""

    time: np.ndarray
    values: dict
    sigmas: dict


@dataclass
class EkfResult:
    """Smoothed (or forward) solution at the IMU epochs, with sigma_* columns (SI),
    the estimated sensor errors, the rejected GPS epochs ``rejected``
    (list of dicts time, nis, innovation_m), the used innovations ``innovations``
    (M,3) m at ``innovation_time``, their normalized squares ``innovation_nis``
    (y' S^-1 y with the predicted innovation covariance S; chi-square, 3 dof, mean 3
    when the IMU and GPS models hold), ``P`` (state covariance at the nodes) and
    ``reinitialized``: times the filter was re-opened after consecutive rejections."""

    solution: NavSolution
    sensor_errors: SensorErrors
    rejected: list
    innovation_time: np.ndarray
    innovations: np.ndarray
    node_time: np.ndarray
    P: np.ndarray
    forward: NavSolution | None = None
    state_names: tuple = ()
    reinitialized: list = field(default_factory=list)
    innovation_nis: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _inv3(M):
    """Inverse of a 3x3 matrix by cofactors (no LAPACK call per GPS epoch)."""
    a, b, c = M[0]
    d, e, f = M[1]
    g, h, i = M[2]
    co = np.array([[e * i - f * h, c * h - b * i, b * f - c * e],
                   [f * g - d * i, a * i - c * g, c * d - a * f],
                   [d * h - e * g, b * g - a * h, a * e - b * d]])
    return co / (a * co[0, 0] + b * co[1, 0] + c * co[2, 0])


def gravity_gradient(r):
    """d g^e / d r^e (3,3) of normal gravity at r (point-mass gravitation plus the
    centrifugal term), s^-2."""
    rn = np.linalg.norm(r)
    u = r / rn
    G = -GM / rn ** 3 * (np.eye(3) - 3.0 * np.outer(u, u))
    return G + OMEGA_E ** 2 * np.diag([1.0, 1.0, 0.0])


class _Layout:
    def __init__(self, opts: FilterOptions):
        names = ["r", "v", "psi", "bg", "ba"]
        if opts.scale_factors:
            names += ["sg", "sa"]
        if opts.gps_offset:
            names += ["d"]
        self.names = names
        self.sl = {n: slice(3 * i, 3 * i + 3) for i, n in enumerate(names)}
        self.n = 3 * len(names)


def _euler_sigma_matrix(R_b_n):
    """M with psi^n = M (droll, dpitch, dheading) (small rotation of R_b^n)."""
    from ..geometry.rotations import matrix_to_rph, ry, rz
    r, p, h = matrix_to_rph(R_b_n)
    Rz, Ry = rz(h), ry(p)
    return np.stack([(Rz @ Ry)[..., :, 0], Rz[..., :, 1], np.broadcast_to([0.0, 0.0, 1.0], np.shape(Rz[..., :, 1]))],
                    axis=-1)


def attitude_covariance_rph(P_psi_e, R_b_e, lat, lon):
    """Covariance (N,3,3) of (roll, pitch, heading) from that of psi^e (N,3,3)."""
    R_n_e = ned_to_ecef_matrix(lat, lon)
    R_e_n = np.swapaxes(R_n_e, -1, -2)
    Mi = np.linalg.inv(_euler_sigma_matrix(R_e_n @ R_b_e))
    T = Mi @ R_e_n
    return T @ P_psi_e @ np.swapaxes(T, -1, -2)


def _gps_covariances(gps, default_sigma):
    """Antenna covariance (N,3,3) in e from the record's sigmas (neu or ecef)."""
    n = len(gps.time)
    if gps.sigmas is None:
        s = np.broadcast_to(np.asarray(default_sigma, float), (n, 3))
        frame = "neu"
    else:
        s, frame = np.asarray(gps.sigmas, float), gps.sigma_frame
    s = np.maximum(s, 1e-4)
    if frame == "ecef":
        return np.einsum("ni,ij->nij", s ** 2, np.eye(3))
    R = ned_to_ecef_matrix(gps.lat, gps.lon)
    D = np.einsum("ni,ij->nij", s ** 2, np.eye(3))      # n, e, u: same variances as n, e, d
    return R @ D @ np.swapaxes(R, -1, -2)


def gps_distance(t, gps_time):
    """Time (s) from each of the epochs ``t`` to the nearest GPS epoch."""
    gt = np.sort(np.asarray(gps_time, float))
    t = np.asarray(t, float)
    j = np.clip(np.searchsorted(gt, t), 1, max(gt.size - 1, 1))
    return np.minimum(np.abs(t - gt[j - 1]), np.abs(t - gt[np.minimum(j, gt.size - 1)]))


def _node_indices(time, gps_time, node_interval_s, free_interval_s=None):
    """IMU epoch indices of the nodes (sorted, unique, including 0 and the last) and,
    for every GPS epoch inside the record, its node index. ``free_interval_s``: the grid
    interval farther than FREE_MARGIN_S from any GPS epoch (None: the same)."""
    n = time.size
    idx = np.clip(np.searchsorted(time, gps_time), 1, n - 1)
    prev = idx - 1
    near = np.where(np.abs(time[prev] - gps_time) <= np.abs(time[idx] - gps_time), prev, idx)
    inside = (gps_time >= time[0]) & (gps_time <= time[-1])
    dt = float(np.median(np.diff(time)))
    step = max(1, int(round(node_interval_s / dt)))
    grid = np.r_[np.arange(0, n, step), n - 1]
    if free_interval_s and gps_time.size:
        dist = gps_distance(time[grid], gps_time)
        coarse = max(step, int(round(free_interval_s / dt)))
        grid = grid[(dist <= FREE_MARGIN_S) | (grid % coarse == 0) | (grid == n - 1)]
    nodes = np.unique(np.r_[grid, near[inside]])
    return nodes, np.where(inside, near, -1)


def state_scale(lay: _Layout, isig, model: ImuErrorModel, opts: FilterOptions):
    """Scale (n,) of the error state: its a priori sigmas (physical units). The filter
    works on x / scale (condition numbers of 1e20 otherwise)."""
    S = lay.sl
    scale = np.empty(lay.n)
    scale[S["r"]] = isig["position"]
    scale[S["v"]] = isig["velocity"]
    scale[S["psi"]] = max(isig["roll"], isig["pitch"], isig["heading"])
    scale[S["bg"]] = model.gyro_bias_sigma
    scale[S["ba"]] = model.accel_bias_sigma
    if opts.scale_factors:
        scale[S["sg"]] = model.gyro_scale_sigma
        scale[S["sa"]] = model.accel_scale_sigma
    if opts.gps_offset:
        scale[S["d"]] = opts.gps_offset_sigma
    return scale


def initial_covariance(lay: _Layout, isig, model: ImuErrorModel, opts: FilterOptions, state0: NavState):
    """A priori covariance (n,n) of the error state at ``state0`` (physical units):
    position, velocity from ``isig``; attitude psi^e from the roll/pitch/heading sigmas
    mapped through the Euler-angle Jacobian at the initial attitude; sensor errors from
    the IMU model; the GPS offset fully correlated with the position (the initial
    position came from the same GPS)."""
    S = lay.sl
    P0 = np.zeros((lay.n, lay.n))
    P0[S["r"], S["r"]] = np.eye(3) * isig["position"] ** 2
    P0[S["v"], S["v"]] = np.eye(3) * isig["velocity"] ** 2
    lat0, lon0, _ = ecef_to_geodetic(state0.r)
    R_n_e0 = ned_to_ecef_matrix(lat0, lon0)
    M0 = _euler_sigma_matrix(R_n_e0.T @ state0.R_b_e)
    Pe = np.diag([isig["roll"], isig["pitch"], isig["heading"]]) ** 2
    P0[S["psi"], S["psi"]] = R_n_e0 @ M0 @ Pe @ M0.T @ R_n_e0.T
    P0[S["bg"], S["bg"]] = np.eye(3) * model.gyro_bias_sigma ** 2
    P0[S["ba"], S["ba"]] = np.eye(3) * model.accel_bias_sigma ** 2
    if opts.scale_factors:
        P0[S["sg"], S["sg"]] = np.eye(3) * model.gyro_scale_sigma ** 2
        P0[S["sa"], S["sa"]] = np.eye(3) * model.accel_scale_sigma ** 2
    if opts.gps_offset:
        # the initial position came from the (offset) GPS: its error is -dd plus the
        # alignment noise, i.e. fully correlated with the offset state
        sd2 = opts.gps_offset_sigma ** 2
        P0[S["d"], S["d"]] = np.eye(3) * sd2
        P0[S["r"], S["r"]] += np.eye(3) * sd2
        P0[S["r"], S["d"]] = P0[S["d"], S["r"]] = -np.eye(3) * sd2
    return P0


def process_noise_density(lay: _Layout, model: ImuErrorModel, opts: FilterOptions):
    """Continuous white-noise spectral densities (n,) of the error state (physical
    units): VRW, ARW, the Gauss-Markov drivers 2 sigma^2 / tau, the GPS offset walk."""
    S = lay.sl
    qc = np.zeros(lay.n)
    qc[S["v"]] = model.vrw ** 2
    qc[S["psi"]] = model.arw ** 2
    qc[S["bg"]] = 2.0 * model.gyro_bias_instability ** 2 / model.gyro_corr_time
    qc[S["ba"]] = 2.0 * model.accel_bias_instability ** 2 / model.accel_corr_time
    if opts.gps_offset:
        qc[S["d"]] = opts.gps_offset_rw ** 2
    return qc


def error_dynamics(lay: _Layout, model: ImuErrorModel):
    """The constant part of the error dynamics matrix F (n,n) (module docstring): dr' = dv,
    Coriolis and Earth rate, Gauss-Markov decay; the attitude- and position-dependent
    blocks are set per segment by :func:`segment_transition`."""
    S = lay.sl
    F = np.zeros((lay.n, lay.n))
    F[S["r"], S["v"]] = np.eye(3)
    Om = skew(OMEGA_IE)
    F[S["v"], S["v"]] = -2.0 * Om
    F[S["psi"], S["psi"]] = -Om
    F[S["bg"], S["bg"]] = -np.eye(3) / model.gyro_corr_time
    F[S["ba"], S["ba"]] = -np.eye(3) / model.accel_corr_time
    return F


def segment_transition(F, lay: _Layout, opts: FilterOptions, qc, C, r_mid, fe, wb, fb, dtseg):
    """Transition Phi (n,n) and process noise Qd (n,n) (physical units) over one segment
    of length ``dtseg`` s: F completed at the segment midpoint (gravity gradient at
    ``r_mid``, -[f^e x] with the mean specific force ``fe``, C = C_b^e; ``wb``, ``fb``
    mean body rate and specific force for the scale factors), Phi = I + F dt + (F dt)^2/2,
    Qd = (Phi Q Phi^T + Q) / 2 with Q = qc |dt| (trapezoid; a negative ``dtseg`` steps
    backward in time, the noise still adds). ``F`` is updated in place."""
    S = lay.sl
    F[S["v"], S["r"]] = gravity_gradient(r_mid)
    F[S["v"], S["psi"]] = -skew(fe)
    F[S["v"], S["ba"]] = C
    F[S["psi"], S["bg"]] = C
    if opts.scale_factors:
        F[S["psi"], S["sg"]] = C * wb[None, :]
        F[S["v"], S["sa"]] = C * fb[None, :]
    Fd = F * dtseg
    Phi = np.eye(lay.n) + Fd + 0.5 * (Fd @ Fd)
    Qd = np.diag(qc * abs(dtseg))
    Qd = 0.5 * (Phi @ Qd @ Phi.T + Qd)
    return Phi, Qd


class _Nominal:
    """The corrected navigation state and sensor-error totals of the closed loop."""

    def __init__(self, lay: _Layout, opts: FilterOptions, state0: NavState, gyro_bias0, accel_bias0):
        self.lay, self.opts = lay, opts
        self.nav = NavState(state0.time, state0.r, state0.v, state0.q)
        self.bg = np.zeros(3) if gyro_bias0 is None else np.asarray(gyro_bias0, float).copy()
        self.ba = np.zeros(3) if accel_bias0 is None else np.asarray(accel_bias0, float).copy()
        self.sg, self.sa, self.d_est = np.zeros(3), np.zeros(3), np.zeros(3)

    def totals(self):
        """Sensor-state totals (n,) (bg, ba, ...; zero elsewhere)."""
        S, v = self.lay.sl, np.zeros(self.lay.n)
        v[S["bg"]], v[S["ba"]] = self.bg, self.ba
        if self.opts.scale_factors:
            v[S["sg"]], v[S["sa"]] = self.sg, self.sa
        if self.opts.gps_offset:
            v[S["d"]] = self.d_est
        return v

    def feedback(self, dx):
        """Closed loop: remove the estimated error dx (physical) from the nominal."""
        S, nav = self.lay.sl, self.nav
        q = quaternion_multiply(rotation_vector_to_quaternion(-dx[S["psi"]]), nav.q)
        self.nav = NavState(nav.time, nav.r - dx[S["r"]], nav.v - dx[S["v"]], q)
        self.bg = self.bg + dx[S["bg"]]
        self.ba = self.ba + dx[S["ba"]]
        if self.opts.scale_factors:
            self.sg = self.sg + dx[S["sg"]]
            self.sa = self.sa + dx[S["sa"]]
        if self.opts.gps_offset:
            self.d_est = self.d_est - dx[S["d"]]


class _GpsUpdater:
    """Sequential GPS position updates at the nodes, with the chi-square innovation
    test, the rejection report and the re-opening after consecutive rejections."""

    def __init__(self, lay: _Layout, opts: FilterOptions, gps, lever, time, meas_at, scale):
        self.lay, self.opts, self.lever, self.time, self.meas_at = lay, opts, lever, time, meas_at
        self.gps_time = np.asarray(gps.time, float)
        self.gps_pos = np.asarray(gps.ecef, float)
        self.gps_cov = _gps_covariances(gps, opts.gps_sigma)
        self.scale = scale
        self.sc_out = scale[:, None] * scale[None, :]
        self.rejected, self.innov_t, self.innov, self.streak, self.reinit, self.innov_nis = [], [], [], [], [], []

    def update(self, k_imu, nominal: _Nominal, P):
        """Sequential GPS updates at node k_imu; returns (dx physical, P)."""
        opts, S, lay, scale = self.opts, self.lay.sl, self.lay, self.scale
        nav, time, streak = nominal.nav, self.time, self.streak
        gps_time, gps_pos, gps_cov = self.gps_time, self.gps_pos, self.gps_cov
        dx_tot = np.zeros(lay.n)
        for j in self.meas_at.get(int(k_imu), ()):
            C = quaternion_to_matrix(nav.q)
            la = C @ self.lever
            pred = nav.r + nav.v * (gps_time[j] - time[k_imu]) + la
            if opts.gps_offset:
                pred = pred + nominal.d_est
            # the state already carries dx_tot from an earlier update at this node
            y = pred - gps_pos[j]
            H = np.zeros((3, lay.n))
            H[:, S["r"]] = np.eye(3)
            H[:, S["psi"]] = -skew(la)
            if opts.gps_offset:
                H[:, S["d"]] = np.eye(3)
            y = y - H @ dx_tot
            Hs = H * scale[None, :]
            Sm = Hs @ P @ Hs.T + gps_cov[j]
            Si = _inv3(Sm)
            nis = float(y @ Si @ y)
            if not np.isfinite(y).all():
                continue
            if nis > opts.chi2:
                streak.append({"time": float(gps_time[j]), "nis": nis,
                               "innovation_m": float(np.linalg.norm(y))})
                if len(streak) < opts.max_rejections:
                    continue
                # divergence: re-open position and velocity to the innovation
                span = max(gps_time[j] - streak[0]["time"], 0.5)
                P = P.copy()
                P[S["r"], S["r"]] += np.diag(y ** 2 + 0.01) / self.sc_out[S["r"], S["r"]]
                P[S["v"], S["v"]] += np.diag((y / span) ** 2 + 0.01) / self.sc_out[S["v"], S["v"]]
                self.reinit.append(float(gps_time[j]))
                streak.clear()
                Sm = Hs @ P @ Hs.T + gps_cov[j]
                Si = _inv3(Sm)
                nis = float(y @ Si @ y)
            else:
                self.rejected.extend(streak)
                streak.clear()
            Kg = P @ Hs.T @ Si                                       # scaled gain
            dxs = Kg @ y
            IKH = np.eye(lay.n) - Kg @ Hs
            P = IKH @ P @ IKH.T + Kg @ gps_cov[j] @ Kg.T              # Joseph form
            dx_tot = dx_tot + dxs * scale
            self.innov_t.append(float(gps_time[j]))
            self.innov.append(-y)
            self.innov_nis.append(nis)
        return dx_tot, P


@dataclass
class _ForwardPass:
    """Forward filter record: nominal (post-feedback) r, v, q at the IMU epochs; at the
    nodes the scaled transitions ``Phis``, predicted and updated covariances, the fed-back
    corrections ``xhat`` (physical) and the sensor-state totals ``sens``."""

    r: np.ndarray
    v: np.ndarray
    q: np.ndarray
    Phis: np.ndarray
    P_pred: np.ndarray
    P_post: np.ndarray
    xhat: np.ndarray
    sens: np.ndarray


def forward_filter(time, dtheta, dv, nodes, lay, opts, model, nominal: _Nominal, updater: _GpsUpdater,
                   P, scale, qc, progress=None) -> _ForwardPass:
    """The forward pass: free-inertial propagation between nodes (vectorized), covariance
    prediction with the segment's transition, GPS updates and closed-loop feedback at
    every node. ``P``: scaled a priori covariance at time[0]."""
    progress = Progress.wrap(progress)
    n_s = lay.n
    phi_all, dvc_all = coning_sculling(dtheta, dv)
    n, K = time.size, nodes.size
    sc_out = scale[:, None] * scale[None, :]
    out_r = np.empty((n, 3))
    out_v = np.empty((n, 3))
    out_q = np.empty((n, 4))
    out_r[0], out_v[0], out_q[0] = nominal.nav.r, nominal.nav.v, nominal.nav.q
    Phis = np.empty((K, n_s, n_s))
    P_pred = np.empty((K, n_s, n_s))
    P_post = np.empty((K, n_s, n_s))
    xhat = np.zeros((K, n_s))
    sens = np.zeros((K, n_s))          # sensor-state totals (bg, ba, ...) after each node
    P_post[0] = P_pred[0] = P
    Phis[0] = np.eye(n_s)

    # measurements at the first epoch
    dx, P = updater.update(0, nominal, P)
    xhat[0] = dx
    nominal.feedback(dx)
    P_post[0] = P
    sens[0] = nominal.totals()

    F = error_dynamics(lay, model)
    ratio = scale[None, :] / scale[:, None]
    for kk in range(1, K):
        a, b = nodes[kk - 1], nodes[kk]
        if kk % 200 == 0:
            progress.check()
        rows = slice(a + 1, b + 1)
        ph, dvc = compensate(time[a:b + 1], phi_all[a:b + 1], dvc_all[a:b + 1], nominal.bg, nominal.ba,
                             nominal.sg if opts.scale_factors else None,
                             nominal.sa if opts.scale_factors else None,
                             dtheta[a:b + 1], dv[a:b + 1])
        q, v, r, dvf, _ = propagate(nominal.nav, time[a:b + 1], ph[1:], dvc[1:], iterations=1,
                                    gravity_stride=max(b - a, 1))
        out_r[rows], out_v[rows], out_q[rows] = r[1:], v[1:], q[1:]
        dtseg = time[b] - time[a]
        m = (b - a) // 2
        wb = fb = None
        if opts.scale_factors:
            wb = ph[1:].sum(axis=0) / dtseg
            fb = dvc[1:].sum(axis=0) / dtseg
        Phi, Qd = segment_transition(F, lay, opts, qc, quaternion_to_matrix(q[m]), r[m],
                                     dvf.sum(axis=0) / dtseg, wb, fb, dtseg)
        Phis_s = Phi * ratio                        # scaled: Phi_ij s_j / s_i
        Pp = Phis_s @ P @ Phis_s.T + Qd / sc_out
        Pp = 0.5 * (Pp + Pp.T)
        nominal.nav = NavState(time[b], r[-1], v[-1], q[-1])
        Phis[kk] = Phis_s
        P_pred[kk] = Pp
        dx, P = updater.update(b, nominal, Pp)
        P = 0.5 * (P + P.T)
        xhat[kk] = dx
        P_post[kk] = P
        nominal.feedback(dx)
        sens[kk] = nominal.totals()
        if kk % 200 == 0:
            progress.set(0.8 * kk / K)
    return _ForwardPass(out_r, out_v, out_q, Phis, P_pred, P_post, xhat, sens)


def rts_smooth(fw: _ForwardPass, scale, smoother=True):
    """Rauch-Tung-Striebel smoother of the closed-loop error state (module docstring):
    smoothed corrections xs (K,n) relative to the post-update nominal at each node and
    their covariances Ps (K,n,n), both physical. ``smoother=False``: xs = 0, Ps = P_k|k."""
    K, n_s = fw.xhat.shape
    xs = np.zeros((K, n_s))
    Ps = np.empty((K, n_s, n_s))
    Ps[-1] = fw.P_post[-1]
    if smoother and K > 1:
        # all gains at once (one batched LAPACK call; small solves in a loop are slow
        # with threaded BLAS): A_k = P_k|k Phi_k+1^T P_k+1|k^-1
        A_all = np.swapaxes(np.linalg.solve(fw.P_pred[1:], fw.Phis[1:] @ fw.P_post[:-1]), -1, -2)
        for kk in range(K - 2, -1, -1):
            A = A_all[kk]
            xs[kk] = A @ (fw.xhat[kk + 1] / scale + xs[kk + 1])
            Ps[kk] = fw.P_post[kk] + A @ (Ps[kk + 1] - fw.P_pred[kk + 1]) @ A.T
    else:
        Ps[:] = fw.P_post
    sc_out = scale[:, None] * scale[None, :]
    return xs * scale[None, :], Ps * sc_out[None]


def _interp_blocks(time, node_t, P_phys, first):
    """Covariance blocks (N,3,3) of the states first..first+2, linear in time between
    the nodes."""
    out = np.empty((time.size, 3, 3))
    for i in range(3):
        for j in range(3):
            out[:, i, j] = np.interp(time, node_t, P_phys[:, first + i, first + j])
    return out


def solution_at_epochs(time, nodes, fw: _ForwardPass, xs_phys, P_phys, smoother=True) -> NavSolution:
    """Smoothed solution at every IMU epoch: per segment the correction runs linearly from
    xs_k to xhat_{k+1} + xs_{k+1}; the sigmas of position (n, e, u), velocity (n, e, d)
    and roll/pitch/heading from the node covariances interpolated linearly in time."""
    n, K = time.size, nodes.size
    node_t = time[nodes]
    start = xs_phys[:-1]
    end = fw.xhat[1:] + xs_phys[1:]
    seg = np.clip(np.searchsorted(nodes, np.arange(n), side="left") - 1, 0, K - 2)
    u = ((time - node_t[seg]) / (node_t[seg + 1] - node_t[seg]))[:, None]
    corr = start[seg] * (1.0 - u) + end[seg] * u
    corr[0] = xs_phys[0]
    if not smoother:
        corr[:] = 0.0
        corr[nodes[1:]] = 0.0
    r_s = fw.r - corr[:, 0:3]
    v_s = fw.v - corr[:, 3:6]
    q_s = quaternion_multiply(rotation_vector_to_quaternion(-corr[:, 6:9]), fw.q)
    return NavSolution(time, r_s, v_s, q_s, epoch_sigmas(time, node_t, P_phys, r_s, q_s))


def epoch_sigmas(time, node_t, P_phys, r_s, q_s):
    """sigma_n/e/u (m), sigma_v_n/e/d (m/s), sigma_roll/pitch/heading (rad) at the epochs
    ``time`` of the solution (r_s, q_s) from the node covariances P_phys (K,n,n) at
    ``node_t``, interpolated linearly in time."""
    Ppsi = _interp_blocks(time, node_t, P_phys, 6)
    lat, lon, _ = ecef_to_geodetic(r_s)
    R_n_e = ned_to_ecef_matrix(lat, lon)
    R_e_n = np.swapaxes(R_n_e, -1, -2)
    Pr = _interp_blocks(time, node_t, P_phys, 0)
    Pv = _interp_blocks(time, node_t, P_phys, 3)
    Pr_n = R_e_n @ Pr @ R_n_e
    Pv_n = R_e_n @ Pv @ R_n_e
    Prph = attitude_covariance_rph(Ppsi, quaternion_to_matrix(q_s), lat, lon)
    sig = lambda M, i: np.sqrt(np.maximum(M[:, i, i], 0.0))   # noqa: E731
    sigmas = {"sigma_n": sig(Pr_n, 0), "sigma_e": sig(Pr_n, 1), "sigma_u": sig(Pr_n, 2),
              "sigma_v_n": sig(Pv_n, 0), "sigma_v_e": sig(Pv_n, 1), "sigma_v_d": sig(Pv_n, 2),
              "sigma_roll": sig(Prph, 0), "sigma_pitch": sig(Prph, 1), "sigma_heading": sig(Prph, 2)}
    return sigmas


def backward_free_inertial(time, dtheta, dv, state: NavState, model: ImuErrorModel,
                           options: FilterOptions | None = None, gyro_bias=None, accel_bias=None,
                           gyro_scale=None, accel_scale=None, P_end=None, progress=None):
    """Free-inertial solution over a leading span without GPS: the epochs ``time``
    (increasing, time[-1] = state.time, the first GPS-aided epoch) are reached by
    mechanizing backward (:func:`.mechanization.propagate_backward`) from ``state`` with
    the sensor errors estimated there (rad/s, m/s^2, dimensionless). ``P_end``: the
    (smoothed) error-state covariance (n,n, physical) at ``state``; it is propagated
    backward node by node with the filter's error dynamics (:func:`segment_transition`
    with negative steps), the process noise adding as in forward prediction, so the
    sigmas grow away from the first fix as the filter predicts. Returns a NavSolution
    (with sigma columns when ``P_end`` is given; the row at time[-1] is ``state``)."""
    progress = Progress.wrap(progress)
    opts = options or FilterOptions()
    lay = _Layout(opts)
    time = np.asarray(time, float)
    n = time.size
    phi_all, dvc_all = coning_sculling(dtheta, dv)
    ph, dvc = compensate(time, phi_all, dvc_all, gyro_bias, accel_bias, gyro_scale, accel_scale, dtheta, dv)
    dt = float(np.median(np.diff(time)))
    step = max(1, int(round(opts.free_node_interval_s / dt)))
    nodes = np.unique(np.r_[0, np.arange(n - 1, -1, -step)])
    out_r, out_v, out_q = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 4))
    out_r[-1], out_v[-1], out_q[-1] = state.r, state.v, state.q
    K = nodes.size
    P_nodes = None if P_end is None else np.empty((K, lay.n, lay.n))
    if P_end is not None:
        P_nodes[-1] = P = np.asarray(P_end, float)
        F, qc = error_dynamics(lay, model), process_noise_density(lay, model, opts)
    nav = state
    for kk in range(K - 1, 0, -1):
        a, b = nodes[kk - 1], nodes[kk]
        if kk % 200 == 0:
            progress.check()
        q, v, r = propagate_backward(nav, time[a:b + 1], ph[a + 1:b + 1], dvc[a + 1:b + 1], iterations=1,
                                     gravity_stride=max(b - a, 1))
        out_r[a:b], out_v[a:b], out_q[a:b] = r[:-1], v[:-1], q[:-1]
        nav = NavState(time[a], r[0], v[0], q[0])
        if P_end is not None:
            dtseg = time[a] - time[b]
            m = (b - a) // 2
            C = quaternion_to_matrix(q[m])
            fb = dvc[a + 1:b + 1].sum(axis=0) / -dtseg
            wb = ph[a + 1:b + 1].sum(axis=0) / -dtseg
            Phi, Qd = segment_transition(F, lay, opts, qc, C, r[m], C @ fb, wb, fb, dtseg)
            P = Phi @ P @ Phi.T + Qd
            P_nodes[kk - 1] = P = 0.5 * (P + P.T)
    sigmas = {} if P_end is None else epoch_sigmas(time, time[nodes], P_nodes, out_r, out_q)
    return NavSolution(time, out_r, out_v, out_q, sigmas)


def sensor_error_history(node_t, lay: _Layout, fw: _ForwardPass, xs_phys, P_phys) -> SensorErrors:
    """Sensor errors at the nodes: totals after the node's update plus the smoothed
    correction, with their sigmas."""
    S = lay.sl
    vals, sigs = {}, {}
    names = {"bg": "gyro_bias", "ba": "accel_bias", "sg": "gyro_scale", "sa": "accel_scale",
             "d": "gps_offset"}
    for key, label in names.items():
        if key not in S:
            continue
        sl = S[key]
        sgn = -1.0 if key == "d" else 1.0
        vals[label] = fw.sens[:, sl] + sgn * xs_phys[:, sl]
        sigs[label] = np.sqrt(np.maximum(np.einsum("kii->ki", P_phys[:, sl, sl]), 0.0))
    return SensorErrors(node_t, vals, sigs)


def run_ekf(time, dtheta, dv, gps, lever_arm_gps, state0: NavState, model: ImuErrorModel,
            options: FilterOptions | None = None, gyro_bias0=None, accel_bias0=None,
            init_sigma=None, progress=None) -> EkfResult:
    """Forward error-state Kalman filter with closed-loop feedback, then RTS smoothing.

    ``time``, ``dtheta``, ``dv``: raw IMU increments (row k over (time[k-1], time[k]]);
    ``gps``: GpsRecord of the antenna (positions ``ecef``, sigmas); ``lever_arm_gps``
    (3,) m in b; ``state0``: initial navigation state at time[0] (from
    :mod:`.alignment`); ``gyro_bias0`` / ``accel_bias0``: initial sensor corrections
    (rad/s, m/s^2). ``init_sigma``: overrides options.init_sigma keys.
    ``progress``: a :class:`..progress.Progress` or feedback (raises
    :class:`..errors.Canceled`).

    Steps: schedule (nodes, GPS epochs per node), a priori covariance
    (:func:`initial_covariance`), forward filter (:func:`forward_filter`: propagation,
    :func:`segment_transition`, GPS updates, feedback), smoother (:func:`rts_smooth`),
    solution and sigmas at the IMU epochs (:func:`solution_at_epochs`) and the sensor
    errors (:func:`sensor_error_history`).
    """
    progress = Progress.wrap(progress)
    opts = options or FilterOptions()
    lay = _Layout(opts)
    time = np.asarray(time, float)
    lever = np.asarray(lever_arm_gps, float).reshape(3)
    nodes, gps_node = _node_indices(time, np.asarray(gps.time, float), opts.node_interval_s,
                                    opts.free_node_interval_s)
    meas_at = {}
    for j, k in enumerate(gps_node):
        if k > 0:
            meas_at.setdefault(int(k), []).append(j)

    isig = dict(opts.init_sigma)
    if init_sigma:
        isig.update(init_sigma)
    scale = state_scale(lay, isig, model, opts)
    P = initial_covariance(lay, isig, model, opts, state0) / (scale[:, None] * scale[None, :])
    qc = process_noise_density(lay, model, opts)
    nominal = _Nominal(lay, opts, state0, gyro_bias0, accel_bias0)
    updater = _GpsUpdater(lay, opts, gps, lever, time, meas_at, scale)
    fw = forward_filter(time, dtheta, dv, nodes, lay, opts, model, nominal, updater, P, scale, qc,
                        progress)
    updater.rejected.extend(updater.streak)
    forward = NavSolution(time, fw.r.copy(), fw.v.copy(), fw.q.copy())
    xs_phys, P_phys = rts_smooth(fw, scale, opts.smoother)
    sol = solution_at_epochs(time, nodes, fw, xs_phys, P_phys, opts.smoother)
    node_t = time[nodes]
    sens = sensor_error_history(node_t, lay, fw, xs_phys, P_phys)
    progress.set(1.0)
    return EkfResult(sol, sens, updater.rejected, np.asarray(updater.innov_t),
                     np.asarray(updater.innov).reshape(-1, 3), node_t, P_phys, forward,
                     tuple(lay.names), updater.reinit, np.asarray(updater.innov_nis))
