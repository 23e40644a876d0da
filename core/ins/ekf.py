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
from .mechanization import (OMEGA_IE, NavSolution, NavState, coning_sculling, compensate,
                            propagate, qmul as quaternion_multiply)

CHI2_3DOF = {0.99: 11.345, 0.999: 16.266, 0.9999: 21.108, 0.99999: 25.902}
DEG_H = np.pi / 180.0 / 3600.0
MICRO_G = 9.80665e-6


@dataclass
class ImuErrorModel:
    """Stochastic model of the IMU for the filter (1-sigma, SI units).

    ``arw`` rad/sqrt(s), ``vrw`` m/s/sqrt(s); biases: ``gyro_bias_sigma`` rad/s,
    ``accel_bias_sigma`` m/s^2 (a priori, turn-on + instability), Gauss-Markov driving
    via ``gyro_bias_instability`` / ``accel_bias_instability`` and correlation times
    ``*_corr_time`` (s); scale factor sigmas (dimensionless, used with
    ``FilterOptions.scale_factors``)."""

    name: str = "navigation"
    arw: float = 0.003 * np.pi / 180 / 60
    vrw: float = 0.003 / 60
    gyro_bias_sigma: float = 0.011 * DEG_H
    gyro_bias_instability: float = 0.01 * DEG_H
    gyro_corr_time: float = 3600.0
    accel_bias_sigma: float = 25.5 * MICRO_G
    accel_bias_instability: float = 5.0 * MICRO_G
    accel_corr_time: float = 3600.0
    gyro_scale_sigma: float = 5e-6
    accel_scale_sigma: float = 5e-6

    @classmethod
    def from_grade(cls, grade) -> "ImuErrorModel":
        """From an ImuGrade-like object (attributes of core.simulation.imu_errors.ImuGrade):
        the stated sensor specification becomes the filter's model. Quantization with
        a dropped remainder adds white noise of N q^2/12 per increment at 200 Hz (N A/D
        samples per increment, each rounded); axis misalignments are folded into the
        scale-factor sigma."""
        dt = 1.0 / 200.0
        arw = grade.gyro_arw_deg_sqrt_h * np.pi / 180 / 60
        vrw = grade.accel_vrw_m_s_sqrt_h / 60.0
        if not getattr(grade, "quantization_carry", True):
            n_s = getattr(grade, "adc_oversampling", 1)
            arw = np.sqrt(arw ** 2 + n_s * grade.gyro_quantum_rad ** 2 / 12.0 / dt)
            vrw = np.sqrt(vrw ** 2 + n_s * grade.accel_quantum_m_s ** 2 / 12.0 / dt)
        gb = np.hypot(grade.gyro_bias_deg_h, grade.gyro_bias_instability_deg_h) * DEG_H
        ab = np.hypot(grade.accel_bias_ug, grade.accel_bias_instability_ug) * MICRO_G
        sf = grade.scale_factor_ppm * 1e-6
        mis = grade.misalignment_urad * 1e-6
        asf = (grade.accel_scale_factor_ppm if grade.accel_scale_factor_ppm is not None
               else grade.scale_factor_ppm) * 1e-6
        act = grade.accel_bias_corr_time_s or grade.gyro_bias_corr_time_s
        tiny = 1e-12
        return cls(grade.name, max(arw, 1e-9), max(vrw, 1e-8), max(gb, tiny),
                   max(grade.gyro_bias_instability_deg_h * DEG_H, tiny), grade.gyro_bias_corr_time_s,
                   max(ab, 1e-9), max(grade.accel_bias_instability_ug * MICRO_G, 1e-10), act,
                   max(np.hypot(sf, mis), 1e-9), max(np.hypot(asf, mis), 1e-9))

    @classmethod
    def preset(cls, name) -> "ImuErrorModel":
        """The model of a named grade of the simulator's table (perfect, navigation,
        sagem, sagem-faulty, tactical)."""
        from ..simulation.imu_errors import get_grade
        return cls.from_grade(get_grade(name))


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
    in ``EkfResult.reinitialized``); ``smoother``: run RTS;
    ``init_sigma``: a priori sigmas of position (m), velocity (m/s), roll, pitch,
    heading (rad)."""

    scale_factors: bool = False
    gps_offset: bool = False
    gps_offset_sigma: float = 0.5
    gps_offset_rw: float = 1e-3
    gps_sigma: tuple = (0.02, 0.02, 0.04)
    node_interval_s: float = 0.1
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


def _node_indices(time, gps_time, node_interval_s):
    """IMU epoch indices of the nodes (sorted, unique, including 0 and the last) and,
    for every GPS epoch inside the record, its node index."""
    n = time.size
    idx = np.clip(np.searchsorted(time, gps_time), 1, n - 1)
    prev = idx - 1
    near = np.where(np.abs(time[prev] - gps_time) <= np.abs(time[idx] - gps_time), prev, idx)
    inside = (gps_time >= time[0]) & (gps_time <= time[-1])
    dt = float(np.median(np.diff(time)))
    step = max(1, int(round(node_interval_s / dt)))
    grid = np.r_[np.arange(0, n, step), n - 1]
    nodes = np.unique(np.r_[grid, near[inside]])
    return nodes, np.where(inside, near, -1)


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
    """
    progress = Progress.wrap(progress)
    opts = options or FilterOptions()
    lay = _Layout(opts)
    n_s = lay.n
    S = lay.sl
    time = np.asarray(time, float)
    lever = np.asarray(lever_arm_gps, float).reshape(3)
    phi_all, dvc_all = coning_sculling(dtheta, dv)
    gps_time = np.asarray(gps.time, float)
    gps_pos = np.asarray(gps.ecef, float)
    gps_cov = _gps_covariances(gps, opts.gps_sigma)
    nodes, gps_node = _node_indices(time, gps_time, opts.node_interval_s)
    meas_at = {}
    for j, k in enumerate(gps_node):
        if k > 0:
            meas_at.setdefault(int(k), []).append(j)

    # a priori sigmas -> scaling of the state
    isig = dict(opts.init_sigma)
    if init_sigma:
        isig.update(init_sigma)
    scale = np.empty(n_s)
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
    P0 = np.zeros((n_s, n_s))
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
    sc_out = scale[:, None] * scale[None, :]
    P = P0 / sc_out                                       # scaled covariance

    # continuous white noise spectral densities (physical units)
    qc = np.zeros(n_s)
    qc[S["v"]] = model.vrw ** 2
    qc[S["psi"]] = model.arw ** 2
    qc[S["bg"]] = 2.0 * model.gyro_bias_instability ** 2 / model.gyro_corr_time
    qc[S["ba"]] = 2.0 * model.accel_bias_instability ** 2 / model.accel_corr_time
    if opts.gps_offset:
        qc[S["d"]] = opts.gps_offset_rw ** 2

    nav = NavState(state0.time, state0.r, state0.v, state0.q)
    bg = np.zeros(3) if gyro_bias0 is None else np.asarray(gyro_bias0, float).copy()
    ba = np.zeros(3) if accel_bias0 is None else np.asarray(accel_bias0, float).copy()
    sg, sa, d_est = np.zeros(3), np.zeros(3), np.zeros(3)

    n = time.size
    K = nodes.size
    out_r = np.empty((n, 3))
    out_v = np.empty((n, 3))
    out_q = np.empty((n, 4))
    out_r[0], out_v[0], out_q[0] = nav.r, nav.v, nav.q
    Phis = np.empty((K, n_s, n_s))
    P_pred = np.empty((K, n_s, n_s))
    P_post = np.empty((K, n_s, n_s))
    xhat = np.zeros((K, n_s))
    sens = np.zeros((K, n_s))          # sensor-state totals (bg, ba, ...) after each node
    P_post[0] = P_pred[0] = P
    Phis[0] = np.eye(n_s)
    rejected, innov_t, innov, streak, reinit, innov_nis = [], [], [], [], [], []
    I_n = np.eye(n_s)

    def sensor_totals():
        v = np.zeros(n_s)
        v[S["bg"]], v[S["ba"]] = bg, ba
        if opts.scale_factors:
            v[S["sg"]], v[S["sa"]] = sg, sa
        if opts.gps_offset:
            v[S["d"]] = d_est
        return v

    def apply_measurements(k_imu, P):
        """Sequential GPS updates at node k_imu; returns (dx physical, P)."""
        dx_tot = np.zeros(n_s)
        for j in meas_at.get(int(k_imu), ()):
            C = quaternion_to_matrix(nav.q)
            la = C @ lever
            pred = nav.r + nav.v * (gps_time[j] - time[k_imu]) + la
            if opts.gps_offset:
                pred = pred + d_est
            # the state already carries dx_tot from an earlier update at this node
            y = pred - gps_pos[j]
            H = np.zeros((3, n_s))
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
                P[S["r"], S["r"]] += np.diag(y ** 2 + 0.01) / sc_out[S["r"], S["r"]]
                P[S["v"], S["v"]] += np.diag((y / span) ** 2 + 0.01) / sc_out[S["v"], S["v"]]
                reinit.append(float(gps_time[j]))
                streak.clear()
                Sm = Hs @ P @ Hs.T + gps_cov[j]
                Si = _inv3(Sm)
                nis = float(y @ Si @ y)
            else:
                rejected.extend(streak)
                streak.clear()
            Kg = P @ Hs.T @ Si                                       # scaled gain
            dxs = Kg @ y
            IKH = I_n - Kg @ Hs
            P = IKH @ P @ IKH.T + Kg @ gps_cov[j] @ Kg.T              # Joseph form
            dx_tot = dx_tot + dxs * scale
            innov_t.append(float(gps_time[j]))
            innov.append(-y)
            innov_nis.append(nis)
        return dx_tot, P

    def feedback(dx):
        nonlocal bg, ba, sg, sa, d_est, nav
        q = quaternion_multiply(rotation_vector_to_quaternion(-dx[S["psi"]]), nav.q)
        nav = NavState(nav.time, nav.r - dx[S["r"]], nav.v - dx[S["v"]], q)
        bg = bg + dx[S["bg"]]
        ba = ba + dx[S["ba"]]
        if opts.scale_factors:
            sg = sg + dx[S["sg"]]
            sa = sa + dx[S["sa"]]
        if opts.gps_offset:
            d_est = d_est - dx[S["d"]]

    # measurements at the first epoch
    dx, P = apply_measurements(0, P)
    xhat[0] = dx
    feedback(dx)
    P_post[0] = P
    sens[0] = sensor_totals()

    F = np.zeros((n_s, n_s))
    F[S["r"], S["v"]] = np.eye(3)
    Om = skew(OMEGA_IE)
    F[S["v"], S["v"]] = -2.0 * Om
    F[S["psi"], S["psi"]] = -Om
    F[S["bg"], S["bg"]] = -np.eye(3) / model.gyro_corr_time
    F[S["ba"], S["ba"]] = -np.eye(3) / model.accel_corr_time
    ratio = scale[None, :] / scale[:, None]
    for kk in range(1, K):
        a, b = nodes[kk - 1], nodes[kk]
        if kk % 200 == 0:
            progress.check()
        rows = slice(a + 1, b + 1)
        ph, dvc = compensate(time[a:b + 1], phi_all[a:b + 1], dvc_all[a:b + 1], bg, ba,
                             sg if opts.scale_factors else None,
                             sa if opts.scale_factors else None,
                             dtheta[a:b + 1], dv[a:b + 1])
        q, v, r, dvf, _ = propagate(nav, time[a:b + 1], ph[1:], dvc[1:], iterations=1,
                                    gravity_stride=max(b - a, 1))
        out_r[rows], out_v[rows], out_q[rows] = r[1:], v[1:], q[1:]
        dtseg = time[b] - time[a]
        m = (b - a) // 2
        C = quaternion_to_matrix(q[m])
        fe = dvf.sum(axis=0) / dtseg
        F[S["v"], S["r"]] = gravity_gradient(r[m])
        F[S["v"], S["psi"]] = -skew(fe)
        F[S["v"], S["ba"]] = C
        F[S["psi"], S["bg"]] = C
        if opts.scale_factors:
            wb = ph[1:].sum(axis=0) / dtseg
            fb = dvc[1:].sum(axis=0) / dtseg
            F[S["psi"], S["sg"]] = C * wb[None, :]
            F[S["v"], S["sa"]] = C * fb[None, :]
        Fd = F * dtseg
        Phi = I_n + Fd + 0.5 * (Fd @ Fd)
        Qd = np.diag(qc * dtseg)
        Qd = 0.5 * (Phi @ Qd @ Phi.T + Qd)
        Phis_s = Phi * ratio                        # scaled: Phi_ij s_j / s_i
        Pp = Phis_s @ P @ Phis_s.T + Qd / sc_out
        Pp = 0.5 * (Pp + Pp.T)
        nav = NavState(time[b], r[-1], v[-1], q[-1])
        Phis[kk] = Phis_s
        P_pred[kk] = Pp
        dx, P = apply_measurements(b, Pp)
        P = 0.5 * (P + P.T)
        xhat[kk] = dx
        P_post[kk] = P
        feedback(dx)
        sens[kk] = sensor_totals()
        if kk % 200 == 0:
            progress.set(0.8 * kk / K)

    rejected.extend(streak)
    forward = NavSolution(time, out_r.copy(), out_v.copy(), out_q.copy())
    # RTS smoother (scaled), xs relative to the post-update nominal at each node
    xs = np.zeros((K, n_s))
    Ps = np.empty((K, n_s, n_s))
    Ps[-1] = P_post[-1]
    if opts.smoother and K > 1:
        # all gains at once (one batched LAPACK call; small solves in a loop are slow
        # with threaded BLAS): A_k = P_k|k Phi_k+1^T P_k+1|k^-1
        A_all = np.swapaxes(np.linalg.solve(P_pred[1:], Phis[1:] @ P_post[:-1]), -1, -2)
        for kk in range(K - 2, -1, -1):
            A = A_all[kk]
            xs[kk] = A @ (xhat[kk + 1] / scale + xs[kk + 1])
            Ps[kk] = P_post[kk] + A @ (Ps[kk + 1] - P_pred[kk + 1]) @ A.T
    else:
        Ps[:] = P_post
    xs_phys = xs * scale[None, :]
    P_phys = Ps * sc_out[None]

    # corrections at the IMU epochs: per segment, linear from xs_k to xhat_{k+1} + xs_{k+1}
    node_t = time[nodes]
    start = xs_phys[:-1]
    end = xhat[1:] + xs_phys[1:]
    seg = np.clip(np.searchsorted(nodes, np.arange(n), side="left") - 1, 0, K - 2)
    u = ((time - node_t[seg]) / (node_t[seg + 1] - node_t[seg]))[:, None]
    corr = start[seg] * (1.0 - u) + end[seg] * u
    corr[0] = xs_phys[0]
    if not opts.smoother:
        corr[:] = 0.0
        corr[nodes[1:]] = 0.0
    r_s = out_r - corr[:, S["r"]]
    v_s = out_v - corr[:, S["v"]]
    q_s = quaternion_multiply(rotation_vector_to_quaternion(-corr[:, S["psi"]]), out_q)
    # covariances at the IMU epochs (linear between nodes)
    Ppsi = np.empty((n, 3, 3))
    for i in range(3):
        for j in range(3):
            Ppsi[:, i, j] = np.interp(time, node_t, P_phys[:, 6 + i, 6 + j])
    lat, lon, _ = ecef_to_geodetic(r_s)
    R_n_e = ned_to_ecef_matrix(lat, lon)
    R_e_n = np.swapaxes(R_n_e, -1, -2)
    Pr = np.empty((n, 3, 3))
    Pv = np.empty((n, 3, 3))
    for i in range(3):
        for j in range(3):
            Pr[:, i, j] = np.interp(time, node_t, P_phys[:, i, j])
            Pv[:, i, j] = np.interp(time, node_t, P_phys[:, 3 + i, 3 + j])
    Pr_n = R_e_n @ Pr @ R_n_e
    Pv_n = R_e_n @ Pv @ R_n_e
    Prph = attitude_covariance_rph(Ppsi, quaternion_to_matrix(q_s), lat, lon)
    sig = lambda M, i: np.sqrt(np.maximum(M[:, i, i], 0.0))   # noqa: E731
    sigmas = {"sigma_n": sig(Pr_n, 0), "sigma_e": sig(Pr_n, 1), "sigma_u": sig(Pr_n, 2),
              "sigma_v_n": sig(Pv_n, 0), "sigma_v_e": sig(Pv_n, 1), "sigma_v_d": sig(Pv_n, 2),
              "sigma_roll": sig(Prph, 0), "sigma_pitch": sig(Prph, 1), "sigma_heading": sig(Prph, 2)}
    sol = NavSolution(time, r_s, v_s, q_s, sigmas)

    # sensor errors at the nodes: totals after the node's update, smoothed correction
    vals, sigs = {}, {}
    names = {"bg": "gyro_bias", "ba": "accel_bias", "sg": "gyro_scale", "sa": "accel_scale",
             "d": "gps_offset"}
    for key, label in names.items():
        if key not in S:
            continue
        sl = S[key]
        sgn = -1.0 if key == "d" else 1.0
        vals[label] = sens[:, sl] + sgn * xs_phys[:, sl]
        sigs[label] = np.sqrt(np.maximum(np.einsum("kii->ki", P_phys[:, sl, sl]), 0.0))
    progress.set(1.0)
    return EkfResult(sol, SensorErrors(node_t, vals, sigs), rejected,
                     np.asarray(innov_t), np.asarray(innov).reshape(-1, 3), node_t, P_phys,
                     forward, tuple(lay.names), reinit, np.asarray(innov_nis))
