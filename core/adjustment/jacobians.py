"""Residuals of the rigorous collinearity equation (docs/formats.md, section 3, paper eq. 3) in the
m frame and their analytic partial derivatives.

For an image observation (line l, sample s) of point X in strip k:

    t = t(l);  pos, R_n^m, (r, p, h) of the IMU centre at t (stored trajectory)
    (r', p', h') = (r, p, h) + delta(t; c_k)              (attitude model, eq. 2 or more)
    R_b^m = R_n^m Rz(h') Ry(p') Rx(r'),  R_c^m = R_b^m R_c^b(bw, bp, bk)
    X0 = pos + R_b^m a_cam + d0 + d1 (t - t_ref)           (GPS terms optional)
    x_c = R_c^m^T (X - X0)
    x = x0 - f x_c1 / x_c3,  y = y0 - f x_c2 / x_c3         (focal plane, mm)

Since the line of a pushbroom observation is implicit (the pose belongs to the observed
line), the misclosure is the focal-plane offset of the projected point from the
observed detector: e = (x - x_obs, y - y_obs) (mm), where (x_obs, y_obs) are the ideal
coordinates of detector s (detector table or line, optional self-calibration terms:
along-track line offset and rotation of each channel, butting offset of the second
array half, Brown distortion about the principal point). It is converted to pixels by
the first-order back-projection onto the observation space,

    v_line   = -(x - x_obs) / (dx/dl)
    v_sample = ((y - y_obs) - (dy/dl) (x - x_obs) / (dx/dl)) / (dy_det/ds),

with the image motion dx/dl, dy/dl (mm per line, at fixed X) computed once from the
approximate solution and dy_det/ds the detector spacing: v is the (computed - observed)
(line, sample) difference in px to first order, so the measurement sigma in px
applies directly. All partials below are analytic (rotation derivatives
dR_x(a)/da = R_x(a) [e_x]x etc.); tests compare them with finite differences.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..geometry.rotations import CAMERA_FLIP, rx, ry, rz, skew

E = np.eye(3)
SX, SY, SZ = skew(E[0]), skew(E[1]), skew(E[2])

STATE_CHUNK = 65536     # observations per block of trajectory interpolation / scale
CAM_SCALARS = ("focal_length", "x0", "y0", "k1", "k2")
CHANNEL_SCALARS = ("dx", "rotation", "butting_dx", "butting_dy")


def camera_labels(cam_prefix, channels):
    return ([f"{cam_prefix}.{k}" for k in CAM_SCALARS]
            + [f"{cam_prefix}.{ch}.{k}" for ch in channels for k in CHANNEL_SCALARS])


def camera_units(channels):
    return ["mm", "mm", "mm", "1/mm^2", "1/mm^4"] + ["mm", "rad", "mm", "mm"] * len(channels)


@dataclass
class Evaluation:
    """``res`` (n, 2) px (computed - observed line, sample); ``J`` (2n, n_free) csr of
    the strip/calibration unknowns; ``JX`` (n, 2, 3) partials w.r.t. the object point;
    ``fp`` (n, 2) focal-plane misclosure in mm."""

    res: np.ndarray
    J: sp.csr_matrix | None
    JX: np.ndarray | None
    fp: np.ndarray


def _rot_t(R, v):
    """R^T v for (3,3) or (n,3,3) R and (n,3) v."""
    if R.ndim == 2:
        return v @ R
    return _mtv(R, v)


def _mv(R, v):
    """R v for stacked (n,3,3) R and (n,3) v (three column updates: several times
    faster than einsum on small trailing dimensions)."""
    return R[:, :, 0] * v[:, 0, None] + R[:, :, 1] * v[:, 1, None] + R[:, :, 2] * v[:, 2, None]


def _mtv(R, v):
    """R^T v for stacked (n,3,3) R and (n,3) v."""
    return R[:, 0, :] * v[:, 0, None] + R[:, 1, :] * v[:, 1, None] + R[:, 2, :] * v[:, 2, None]


def _cross_e(axis, v):
    """e_axis x v for (n,3) v (unit basis vector e_axis)."""
    out = np.zeros_like(v)
    j, k = (axis + 1) % 3, (axis + 2) % 3
    out[:, j] = -v[:, k]
    out[:, k] = v[:, j]
    return out


def _apply_T(T, G):
    """T @ G for the lower-triangular (n,2,2) pixel maps T and G (n,2,m), elementwise."""
    out = np.empty_like(G)
    out[:, 0] = T[:, 0, 0, None] * G[:, 0]
    out[:, 1] = T[:, 1, 0, None] * G[:, 0] + T[:, 1, 1, None] * G[:, 1]
    return out


def _rph_matrix(ang):
    """R_b^n = Rz(h) Ry(p) Rx(r) in closed form (n,3,3), and (sin h, cos h)."""
    sr, cr = np.sin(ang[:, 0]), np.cos(ang[:, 0])
    sp_, cp = np.sin(ang[:, 1]), np.cos(ang[:, 1])
    sh, ch = np.sin(ang[:, 2]), np.cos(ang[:, 2])
    R = np.empty((ang.shape[0], 3, 3))
    R[:, 0, 0] = ch * cp
    R[:, 0, 1] = ch * sp_ * sr - sh * cr
    R[:, 0, 2] = ch * sp_ * cr + sh * sr
    R[:, 1, 0] = sh * cp
    R[:, 1, 1] = sh * sp_ * sr + ch * cr
    R[:, 1, 2] = sh * sp_ * cr - ch * sr
    R[:, 2, 0] = -sp_
    R[:, 2, 1] = cp * sr
    R[:, 2, 2] = cp * cr
    return R, (sh, ch)


class ObservationGeometry:
    """Per-observation constants (times, trajectory states, detector coordinates) and
    the evaluation of residuals and Jacobians for given parameters and points.

    ``blocks``: naming of the parameter blocks, built by :mod:`bundle`:
    ``attitude[strip]``, ``gps[strip]``, ``boresight[camera]``, ``lever_arm``,
    ``camera[camera]`` (block names in the ParameterSet).
    """

    def __init__(self, problem, models, blocks, line_shift=0.0, states_only=False):
        """``line_shift``: evaluate the trajectory at the observed line + this;
        ``states_only``: only the trajectory states (for the image-motion difference)."""
        self.problem = problem
        self.models = models
        self.blocks = blocks
        obs = problem.observations
        n = len(obs)
        self.n = n
        self.strip_names = list(problem.strips)
        self.cam_names = list(problem.cameras)
        self.strip_idx = -np.ones(n, np.int64)
        for si, name in enumerate(self.strip_names):
            self.strip_idx[obs.strip == name] = si
        if (self.strip_idx < 0).any():
            bad = sorted({str(v) for v in obs.strip[self.strip_idx < 0]})
            raise ValueError(f"observations of unknown strip(s) {bad[:5]} (strips: {self.strip_names})")
        self.t = np.zeros(n)
        self.pos = np.zeros((n, 3))
        self.R_n_m = np.zeros((n, 3, 3))
        self.rph = np.zeros((n, 3))
        self.tau = np.zeros(n)
        self.a_cam = np.zeros((n, 3))
        self.cam_idx = np.zeros(n, np.int64)
        self.xm = np.zeros(n)
        self.ym = np.zeros(n)
        self.ystep = np.ones(n)
        self.yc = np.zeros(n)
        self.half = np.zeros(n)
        self.chan_idx = np.zeros(n, np.int64)      # index of the channel within its camera
        self.strip_rows = {}
        self.basis = {}
        self.gps_extra = np.zeros((n, 3))
        for si, name in enumerate(self.strip_names):
            s = problem.strips[name]
            idx = np.flatnonzero(self.strip_idx == si)
            self.strip_rows[name] = idx
            cam = s.camera
            ci = self.cam_names.index(cam.name)
            self.cam_idx[idx] = ci
            if not idx.size:
                self.basis[name] = sp.csr_matrix((0, models[name].n_coef))
                continue
            t = s.line_times.time(obs.line[idx] + line_shift)
            self.t[idx] = t
            from ..geometry.trajectory import TrajectoryInterpolator
            interp = getattr(s, "_interp", None)
            if interp is None or interp.trajectory is not s.trajectory:
                interp = TrajectoryInterpolator(s.trajectory, problem.frame)
                s._interp = interp
            outside = (t < interp.t_start) | (t > interp.t_end)
            if outside.any():
                raise ValueError(f"strip {name}: {int(outside.sum())} observation(s) at times outside "
                                 f"the trajectory ({interp.t_start:.3f} .. {interp.t_end:.3f} s)")
            for a in range(0, idx.size, STATE_CHUNK):       # bounded temporaries
                sl, tt = idx[a:a + STATE_CHUNK], t[a:a + STATE_CHUNK]
                smp = interp.at(tt)
                rph = smp.rph
                pos = smp.pos_m
                if s.correction is not None:
                    rph = rph + s.correction.attitude_correction(tt)
                    pos = pos + s.correction.gps_correction(tt)
                self.rph[sl], self.pos[sl], self.R_n_m[sl] = rph, pos, smp.R_n_m
            self.tau[idx] = t - models[name].t_ref
            self.a_cam[idx] = s.lever_arm_camera
            self.basis[name] = models[name].basis(t)
            for k, ch in enumerate(() if states_only else cam.channel_names):
                sel = idx[obs.channel[idx] == ch]
                if not sel.size:
                    continue
                c = cam.channel(ch)
                smp_ = obs.sample[sel]
                x, y = c.detector_xy(smp_)
                _, y1 = c.detector_xy(smp_ + 0.5)
                _, y0 = c.detector_xy(smp_ - 0.5)
                self.xm[sel], self.ym[sel], self.ystep[sel] = x, y, y1 - y0
                _, yce = c.detector_xy(np.array([0.5 * (c.detectors - 1)]))
                self.yc[sel] = yce[0]
                self.half[sel] = (smp_ >= c.detectors / 2.0).astype(float)
                self.chan_idx[sel] = k
        self.T = None

    # -- parameter access ---------------------------------------------------------
    def _values(self, params):
        cams = self.problem.cameras
        nc = len(self.cam_names)
        f = np.zeros(nc)
        pp = np.zeros((nc, 2))
        k12 = np.zeros((nc, 2))
        dist_fixed = []
        chan = []
        R_cb = np.zeros((nc, 3, 3))
        bs = np.zeros((nc, 3))
        for ci, cn in enumerate(self.cam_names):
            cam = cams[cn]
            b = params[self.blocks["boresight"][cn]].value
            bs[ci] = b
            R_cb[ci] = CAMERA_FLIP @ (rx(b[0]) @ ry(b[1]) @ rz(b[2]))
            v = params[self.blocks["camera"][cn]].value
            f[ci], pp[ci] = v[0], v[1:3]
            k12[ci] = (cam.distortion.k1 + v[3], cam.distortion.k2 + v[4])
            dist_fixed.append((cam.distortion.k3, cam.distortion.p1, cam.distortion.p2))
            chan.append(v[5:].reshape(-1, 4))
        return f, pp, k12, np.array(dist_fixed), chan, R_cb, bs

    # -- evaluation ---------------------------------------------------------------
    def attitude_offsets(self, params):
        """(n,3) roll/pitch/heading corrections (rad) of every observation's line from
        the strips' attitude models at the current parameters (paper eq. 2 and beyond)."""
        dA = np.zeros((self.n, 3))
        for name in self.strip_names:
            idx = self.strip_rows[name]
            if idx.size:
                K = self.models[name].n_coef
                dA[idx] = np.asarray(self.basis[name] @ params[self.blocks["attitude"][name]].value.reshape(3, K).T)
        return dA

    def evaluate(self, params, X, point_idx, jac=True, fp_only=False, dense=False):
        """Residuals (and Jacobians) at the parameters' current values and points X.
        ``dense``: return J as a dense (2n, n_free) array instead of csr."""
        n = self.n
        f_c, pp_c, k12_c, dfix_c, chan_c, R_cb_c, bs_c = self._values(params)
        ci = self.cam_idx
        # attitude corrections
        ang = self.rph + self.attitude_offsets(params)
        R_b_n, (sin_h, cos_h) = _rph_matrix(ang)
        R_b_m = self.R_n_m @ R_b_n
        # one camera: a constant R_c^b (no per-observation copies)
        R_cb = R_cb_c[0] if len(self.cam_names) == 1 else R_cb_c[ci]
        lever = params.get(self.blocks["lever_arm"])
        a_cam = self.a_cam if lever is None or not lever.free.any() and np.all(lever.value == lever.prior) \
            else np.broadcast_to(lever.value, (n, 3))
        X0 = self.pos + (_mv(R_b_m, a_cam) if a_cam.ndim == 2 and a_cam.shape[0] == n
                         else _mv(R_b_m, np.broadcast_to(a_cam, (n, 3))))
        d0 = np.zeros((n, 3))
        d1 = np.zeros((n, 3))
        for si, name in enumerate(self.strip_names):
            g = params.get(self.blocks["gps"][name])
            idx = self.strip_rows[name]
            if g is not None and idx.size:
                d0[idx], d1[idx] = g.value[:3], g.value[3:]
        X0 = X0 + d0 + d1 * self.tau[:, None]
        u = X[point_idx] - X0
        w = _mtv(R_b_m, u)                              # R_b^m^T u (body frame)
        xc = _rot_t(R_cb, w)                            # R_c^b^T w (camera frame)
        z = xc[:, 2]
        f = f_c[ci]
        x = pp_c[ci, 0] - f * xc[:, 0] / z
        y = pp_c[ci, 1] - f * xc[:, 1] / z
        # observed detector, self-calibration terms, distortion (ideal coordinates):
        # they depend on the camera unknowns only, cached while those do not change
        ckey = (f_c.tobytes(), pp_c.tobytes(), k12_c.tobytes(), dfix_c.tobytes(),
                b"".join(c_.tobytes() for c_ in chan_c))
        ideal = self.__dict__.get("_ideal_cache")
        if ideal is None or ideal[0] != ckey:
            ch = np.zeros((n, 4))
            for c in range(len(self.cam_names)):
                m = ci == c
                ch[m] = chan_c[c][self.chan_idx[m]]
            mx = self.xm + ch[:, 0] + ch[:, 1] * (self.ym - self.yc) + self.half * ch[:, 2]
            my = self.ym + self.half * ch[:, 3]
            xp, yp = mx - pp_c[ci, 0], my - pp_c[ci, 1]
            k1, k2 = k12_c[ci, 0], k12_c[ci, 1]
            k3, p1, p2 = dfix_c[ci, 0], dfix_c[ci, 1], dfix_c[ci, 2]
            r2 = xp * xp + yp * yp
            rad = k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
            ox = mx + xp * rad + p1 * (r2 + 2 * xp * xp) + 2 * p2 * xp * yp
            oy = my + yp * rad + p2 * (r2 + 2 * yp * yp) + 2 * p1 * xp * yp
            ideal = self._ideal_cache = (ckey, (ox, oy, xp, yp, r2, k1, k2, k3, p1, p2))
        ox, oy, xp, yp, r2, k1, k2, k3, p1, p2 = ideal[1]
        fp = np.column_stack([x - ox, y - oy])
        if fp_only:
            return Evaluation(None, None, None, fp)
        T = self.T
        if T is None:
            raise RuntimeError("set_line_scale() must be called before evaluate()")
        res = np.column_stack([T[:, 0, 0] * fp[:, 0],
                               T[:, 1, 0] * fp[:, 0] + T[:, 1, 1] * fp[:, 1]])   # T lower triangular
        if not jac:
            return Evaluation(res, None, None, fp)
        # d(x, y)/d(x_c)
        Jp = np.zeros((n, 2, 3))
        Jp[:, 0, 0] = -f / z
        Jp[:, 0, 2] = f * xc[:, 0] / z ** 2
        Jp[:, 1, 1] = -f / z
        Jp[:, 1, 2] = f * xc[:, 1] / z ** 2
        # d e / d X = Jp R_c^m^T  (n,2,3); Jp = -f/z [[1, 0, -x1/z], [0, 1, -x2/z]], so
        # its rows combine the columns of R_c^m (elementwise, no stacked products)
        R_c_m = R_b_m @ R_cb
        fz = (-f / z)[:, None]
        r0, r1 = (xc[:, 0] / z)[:, None], (xc[:, 1] / z)[:, None]
        AX = np.empty((n, 2, 3))
        AX[:, 0, :] = fz * (R_c_m[:, :, 0] - r0 * R_c_m[:, :, 2])
        AX[:, 1, :] = fz * (R_c_m[:, :, 1] - r1 * R_c_m[:, :, 2])
        rows, cols, vals = [], [], []
        # the (row, column) indices of the Jacobian entries depend only on the geometry
        # and on which parameters are free: cached between iterations
        cache = self.__dict__.setdefault("_index_cache", {})

        def add(idx, G, colmap, tag):
            """Entries of the dense derivative G (len(idx), 2, m) on columns colmap (m,)."""
            free = colmap >= 0
            if not free.any() or not len(idx):
                return
            Gt = _apply_T(T if len(idx) == n else T[idx], G if free.all() else G[:, :, free])
            key = (tag, colmap.tobytes())
            rc = cache.get(key)
            if rc is None:
                r = (2 * idx[:, None, None] + np.arange(2)[None, :, None]) + np.zeros(Gt.shape, np.int64)
                c = np.broadcast_to(colmap[free][None, None, :], Gt.shape)
                rc = cache[key] = (r.ravel().astype(np.int32), c.ravel().astype(np.int32))
            rows.append(rc[0]), cols.append(rc[1]), vals.append(Gt.ravel())

        # attitude: d x_c / d a = R_c^b^T [dR_b^n_a^T u_n - R_b^m^T R_n^m dR_b^n_a a_cam]
        # with dR/dr = R [e_x]x, dR/dp = [a_p]x R (a_p = Rz(h) e_y), dR/dh = [e_z]x R:
        # body-frame terms -e_x x (w + a_cam), -R^T (a_p x q), -R^T (e_z x q), q = u_n + R a_cam
        u_n = _mtv(self.R_n_m, u)
        q = u_n + _mv(R_b_n, np.broadcast_to(a_cam, (n, 3)))
        a_p = np.column_stack([-sin_h, cos_h, np.zeros_like(sin_h)])
        db = (-_cross_e(0, w + a_cam),
              -_mtv(R_b_n, np.column_stack([a_p[:, 1] * q[:, 2], -a_p[:, 0] * q[:, 2],
                                            a_p[:, 0] * q[:, 1] - a_p[:, 1] * q[:, 0]])),
              -_mtv(R_b_n, _cross_e(2, q)))
        Ga = np.zeros((n, 2, 3))
        for a in range(3):
            v = _rot_t(R_cb, db[a])
            # Jp has the pattern [[j00, 0, j02], [0, j11, j12]]
            Ga[:, 0, a] = Jp[:, 0, 0] * v[:, 0] + Jp[:, 0, 2] * v[:, 2]
            Ga[:, 1, a] = Jp[:, 1, 1] * v[:, 1] + Jp[:, 1, 2] * v[:, 2]
        Gat = _apply_T(T, Ga)
        for name in self.strip_names:
            idx = self.strip_rows[name]
            if not idx.size:
                continue
            colmap = params.cols(self.blocks["attitude"][name])
            key = ("attitude", name, colmap.tobytes())
            ent = cache.get(key)
            if ent is None:
                K = self.models[name].n_coef
                B = self.basis[name].tocoo()
                i, k, phi = B.row, B.col, B.data
                r = 2 * idx[i][:, None, None] + np.arange(2)[None, :, None] + np.zeros((1, 1, 3), np.int64)
                c = colmap[np.arange(3)[None, None, :] * K + k[:, None, None]] + np.zeros((1, 2, 1), np.int64)
                ok = c >= 0
                ent = cache[key] = (idx[i], phi, ok, r[ok].astype(np.int32), c[ok].astype(np.int32))
            oi, phi, ok, r_ok, c_ok = ent
            # entries (nnz, 2 rows, 3 axes)
            v = Gat[oi] * phi[:, None, None]
            rows.append(r_ok), cols.append(c_ok), vals.append(v[ok])
        # GPS terms
        for name in self.strip_names:
            g = params.get(self.blocks["gps"][name])
            idx = self.strip_rows[name]
            if g is None or not g.free.any() or not idx.size:
                continue
            G = np.concatenate([-AX[idx], -AX[idx] * self.tau[idx, None, None]], axis=2)
            add(idx, G, params.cols(self.blocks["gps"][name]), ("gps", name))
        # lever arm (shared): d e / d a_cam = -AX R_b^m
        if lever is not None and lever.free.any():
            add(np.arange(n), -AX @ R_b_m, params.cols(self.blocks["lever_arm"]), ("lever_arm",))
        # boresight and camera, per camera
        for c_i, cn in enumerate(self.cam_names):
            idx = np.flatnonzero(ci == c_i)
            if not idx.size:
                continue
            full = idx.size == n                          # one camera: no row copies
            sl = slice(None) if full else idx
            bcols = params.cols(self.blocks["boresight"][cn])
            if (bcols >= 0).any():
                b = bs_c[c_i]
                Bx, By, Bz = rx(b[0]), ry(b[1]), rz(b[2])
                dRcb = (CAMERA_FLIP @ Bx @ SX @ By @ Bz, CAMERA_FLIP @ Bx @ By @ SY @ Bz,
                        CAMERA_FLIP @ Bx @ By @ Bz @ SZ)
                Jpi, wi = Jp[sl], w[sl]
                G = np.empty((idx.size, 2, 3))
                for a, dR in enumerate(dRcb):
                    v = wi @ dR                          # d x_c / d b_a
                    G[:, 0, a] = Jpi[:, 0, 0] * v[:, 0] + Jpi[:, 0, 2] * v[:, 2]
                    G[:, 1, a] = Jpi[:, 1, 1] * v[:, 1] + Jpi[:, 1, 2] * v[:, 2]
                add(idx, G, bcols, ("boresight", cn))
            ccols = params.cols(self.blocks["camera"][cn])
            if (ccols >= 0).any():
                add(idx, self._camera_partials(idx, xc, z, f, xp, yp, r2, k1, k2, k3, p1, p2, len(chan_c[c_i])),
                    ccols, ("camera", cn))
        nf = params.n_free
        if dense:
            J = np.zeros((2 * n, nf))
            Jf = J.reshape(-1)
            lin = cache.setdefault(("linear", nf), {})
            for r_, c_, v_ in zip(rows, cols, vals):
                li = lin.get(id(r_))
                if li is None or li[0] is not r_:
                    dt_ = np.int32 if 2 * n * nf < 2 ** 31 else np.int64
                    li = lin[id(r_)] = (r_, r_.astype(dt_) * nf + c_)
                Jf[li[1]] = v_                   # every (row, column) occurs once
        elif rows:
            J = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(2 * n, nf))
        else:
            J = sp.csr_matrix((2 * n, nf))
        return Evaluation(res, J, _apply_T(T, AX), fp)

    def _camera_partials(self, idx, xc, z, f, xp, yp, r2, k1, k2, k3, p1, p2, n_chan):
        """d e / d (f, x0, y0, k1, k2, per channel dx, rotation, butting dx, dy) (n,2,m)."""
        xp, yp, r2 = xp[idx], yp[idx], r2[idx]
        k1, k2, k3, p1, p2 = k1[idx], k2[idx], k3[idx], p1[idx], p2[idx]
        R = k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
        dR = k1 + 2 * k2 * r2 + 3 * k3 * r2 ** 2            # dR / d(r^2)
        # d(o)/d(xp, yp) of o = m + Delta(m - pp)
        oxx = 1 + R + 2 * xp * xp * dR + 6 * p1 * xp + 2 * p2 * yp
        oxy = 2 * xp * yp * dR + 2 * p1 * yp + 2 * p2 * xp
        oyx = 2 * xp * yp * dR + 2 * p2 * xp + 2 * p1 * yp
        oyy = 1 + R + 2 * yp * yp * dR + 6 * p2 * yp + 2 * p1 * xp
        m = len(CAM_SCALARS) + len(CHANNEL_SCALARS) * n_chan
        G = np.zeros((idx.size, 2, m))
        G[:, 0, 0] = -xc[idx, 0] / z[idx]
        G[:, 1, 0] = -xc[idx, 1] / z[idx]
        # x0: projected x moves by 1, o moves by -(d o / d xp) + 1 (m fixed, xp = m - x0)
        G[:, 0, 1] = 1 + (oxx - 1)
        G[:, 1, 1] = oyx
        G[:, 0, 2] = oxy
        G[:, 1, 2] = 1 + (oyy - 1)
        G[:, 0, 3], G[:, 1, 3] = -xp * r2, -yp * r2
        G[:, 0, 4], G[:, 1, 4] = -xp * r2 ** 2, -yp * r2 ** 2
        ch = self.chan_idx[idx]
        dy = self.ym[idx] - self.yc[idx]
        h = self.half[idx]
        rows = np.arange(idx.size)
        base = len(CAM_SCALARS) + len(CHANNEL_SCALARS) * ch
        # d e / d mx = -(oxx, oyx), d e / d my = -(oxy, oyy)
        for off, sx, sy in ((0, 1.0, 0.0), (1, dy, 0.0), (2, h, 0.0), (3, 0.0, h)):
            G[rows, 0, base + off] = -(oxx * sx + oxy * sy)
            G[rows, 1, base + off] = -(oyx * sx + oyy * sy)
        return G

    def rays(self, params):
        """Perspective centres X0 (n,3) and unit ray directions (n,3) in m of the
        observations at the current parameters (for forward intersection)."""
        f_c, pp_c, k12_c, dfix_c, chan_c, R_cb_c, bs_c = self._values(params)
        ci = self.cam_idx
        # reuse evaluate() with a point far along the camera axis is not possible:
        # compute pose and ideal detector coordinates directly
        ang = self.rph + self.attitude_offsets(params)
        R_b_m = self.R_n_m @ (rz(ang[:, 2]) @ ry(ang[:, 1]) @ rx(ang[:, 0]))
        R_c_m = R_b_m @ R_cb_c[ci]
        X0 = self.pos + np.einsum("nij,nj->ni", R_b_m, self.a_cam)
        for name in self.strip_names:
            g = params.get(self.blocks["gps"][name])
            idx = self.strip_rows[name]
            if g is not None and idx.size:
                X0[idx] += g.value[:3] + g.value[3:] * self.tau[idx, None]
        # ideal coordinates of the observed detectors (self-calibration terms at zero
        # effect beyond the camera's own distortion is fine for approximations)
        xp, yp = self.xm - pp_c[ci, 0], self.ym - pp_c[ci, 1]
        k1, k2 = k12_c[ci, 0], k12_c[ci, 1]
        r2 = xp * xp + yp * yp
        rad = k1 * r2 + k2 * r2 ** 2 + dfix_c[ci, 0] * r2 ** 3
        xc = np.column_stack([xp * (1 + rad), yp * (1 + rad), -f_c[ci]])
        d = np.einsum("nij,nj->ni", R_c_m, xc)
        return X0, d / np.linalg.norm(d, axis=1, keepdims=True)

    # -- scale to pixels ----------------------------------------------------------
    def set_line_scale(self, params, X, point_idx, h=0.5):
        """Image motion dx/dl, dy/dl (mm per line) at the current solution by a forward
        difference of the pose over h lines, and the (n,2,2) map T to pixels."""
        # one-sided difference: the scale only maps the misclosure to pixels (weights),
        # the solution of noise-free data does not depend on it
        plus = ObservationGeometry(self.problem, self.models, self.blocks, line_shift=h, states_only=True)
        for k in ("xm", "ym", "ystep", "yc", "half", "chan_idx"):
            setattr(plus, k, getattr(self, k))
        d = np.empty((self.n, 2))
        for a in range(0, self.n, STATE_CHUNK):             # bounded temporaries
            rows = np.arange(a, min(a + STATE_CHUNK, self.n))
            ep = plus.take(rows).evaluate(params, X, point_idx[rows], jac=False, fp_only=True).fp
            e0 = self.take(rows).evaluate(params, X, point_idx[rows], jac=False, fp_only=True).fp
            d[rows] = (ep - e0) / h
        dxdl, dydl = d[:, 0], d[:, 1]
        small = np.abs(dxdl) < 1e-9
        if small.any():
            raise ValueError(f"{int(small.sum())} observation(s) without image motion along track "
                             f"(the aircraft does not move?)")
        T = np.zeros((self.n, 2, 2))
        T[:, 0, 0] = -1.0 / dxdl
        T[:, 1, 0] = -dydl / (dxdl * self.ystep)
        T[:, 1, 1] = 1.0 / self.ystep
        self.T = T
        self.dxdl, self.dydl = dxdl, dydl
        return T

    def subset(self, mask):
        """A geometry restricted to the observations in ``mask`` (bool (n,))."""
        return self.take(np.flatnonzero(mask))

    def take(self, keep):
        """A geometry of the observations ``keep`` (int indices, any order: the new
        geometry's observation k is observation keep[k] of this one)."""
        g = object.__new__(ObservationGeometry)
        g.__dict__.update(self.__dict__)
        g._index_cache = {}
        g._ideal_cache = None
        keep = np.asarray(keep, np.int64)
        g.n = keep.size
        for k in ("strip_idx", "t", "pos", "R_n_m", "rph", "tau", "a_cam", "cam_idx", "xm", "ym",
                  "ystep", "yc", "half", "chan_idx", "gps_extra"):
            setattr(g, k, getattr(self, k)[keep])
        if self.T is not None:
            g.T = self.T[keep]
            g.dxdl, g.dydl = self.dxdl[keep], self.dydl[keep]
        g.strip_rows, g.basis = {}, {}
        for si, name in enumerate(self.strip_names):
            k = np.flatnonzero(g.strip_idx == si)
            g.strip_rows[name] = k
            pos_in_strip = np.searchsorted(self.strip_rows[name], keep[k])
            g.basis[name] = self.basis[name][pos_in_strip]
        return g
