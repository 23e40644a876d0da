"""Rotation conventions of docs/formats.md, section 2, vectorized over leading axes.

Elementary rotations are active and right-handed. Angles in radians.
- body attitude:   R_b^n = Rz(heading) Ry(pitch) Rx(roll)
- camera mounting: R_c^b = diag(1,-1,-1) Rx(bw) Ry(bp) Rz(bk)
- photogrammetric: R_c^k = Rx(omega) Ry(phi) Rz(kappa)
Quaternions are [w, x, y, z], Hamilton convention, q -> R active.
"""
from __future__ import annotations

import numpy as np

CAMERA_FLIP = np.diag([1.0, -1.0, -1.0])


def _elementary(a, i, j):
    a = np.asarray(a, float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    k = 3 - i - j
    R[..., k, k] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def rx(a):
    """Rx(a) = [[1,0,0],[0,c,-s],[0,s,c]]."""
    return _elementary(a, 1, 2)


def ry(a):
    """Ry(a) = [[c,0,s],[0,1,0],[-s,0,c]]."""
    return _elementary(a, 2, 0)


def rz(a):
    """Rz(a) = [[c,-s,0],[s,c,0],[0,0,1]]."""
    return _elementary(a, 0, 1)


def compose(*mats):
    """Product of (stacks of) 3x3 matrices, left to right, broadcast over leading axes.
    einsum instead of ``@``: stacked matmul goes through BLAS, whose kernels pick
    code paths by memory alignment, so ``@`` can differ in the last bit run to run."""
    out = np.asarray(mats[0], float)
    for m in mats[1:]:
        out = np.einsum("...ij,...jk->...ik", out, np.asarray(m, float))
    return out


def rph_to_matrix(roll, pitch, heading):
    """R_b^n = Rz(h) Ry(p) Rx(r): body (FRD) to local level NED."""
    return compose(rz(heading), ry(pitch), rx(roll))


def matrix_to_rph(R):
    """Inverse of :func:`rph_to_matrix`: (roll, pitch, heading), heading in (-pi, pi]."""
    R = np.asarray(R, float)
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = np.arctan2(-R[..., 2, 0], np.hypot(R[..., 2, 1], R[..., 2, 2]))
    heading = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return roll, pitch, heading


def opk_to_matrix(omega, phi, kappa):
    """R_c^k = Rx(omega) Ry(phi) Rz(kappa)."""
    return rx(omega) @ ry(phi) @ rz(kappa)


def matrix_to_opk(R):
    """Inverse of :func:`opk_to_matrix`: (omega, phi, kappa)."""
    R = np.asarray(R, float)
    omega = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
    phi = np.arctan2(R[..., 0, 2], np.hypot(R[..., 1, 2], R[..., 2, 2]))
    kappa = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    return omega, phi, kappa


def boresight_matrix(bw, bp, bk):
    """R_c^b = diag(1,-1,-1) Rx(bw) Ry(bp) Rz(bk) (camera x forward, y left, z up)."""
    return CAMERA_FLIP @ (rx(bw) @ ry(bp) @ rz(bk))


def matrix_to_boresight(R_c_b):
    """Inverse of :func:`boresight_matrix`: (bw, bp, bk)."""
    return matrix_to_opk(CAMERA_FLIP @ np.asarray(R_c_b, float))


def matrix_to_quaternion(R):
    """Unit quaternion [w,x,y,z] of rotation matrices (...,3,3), w >= 0 (Shepperd's method)."""
    R = np.asarray(R, float)
    shape = R.shape[:-2]
    R = R.reshape(-1, 3, 3)
    tr = np.trace(R, axis1=1, axis2=2)
    diag = np.stack([R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    case = np.argmax(np.column_stack([tr, diag]), axis=1)
    q = np.empty((R.shape[0], 4))
    m = case == 0
    s = 2.0 * np.sqrt(1.0 + tr[m])
    q[m] = np.column_stack([0.25 * s, (R[m, 2, 1] - R[m, 1, 2]) / s,
                            (R[m, 0, 2] - R[m, 2, 0]) / s, (R[m, 1, 0] - R[m, 0, 1]) / s])
    for i in range(3):
        m = case == i + 1
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[m, i, i] - R[m, j, j] - R[m, k, k])
        qi = np.empty((m.sum(), 4))
        qi[:, 0] = (R[m, k, j] - R[m, j, k]) / s
        qi[:, 1 + i] = 0.25 * s
        qi[:, 1 + j] = (R[m, j, i] + R[m, i, j]) / s
        qi[:, 1 + k] = (R[m, k, i] + R[m, i, k]) / s
        q[m] = qi
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return q.reshape(shape + (4,))


def quaternion_to_matrix(q):
    """Rotation matrices (...,3,3) of quaternions [w,x,y,z] (normalized first)."""
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quaternion_multiply(a, b):
    """Hamilton product a * b (rotation b first, then a)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def rotation_vector_to_quaternion(v):
    """Quaternion of a rotation vector (axis * angle, rad), exact for any angle."""
    v = np.asarray(v, float)
    ang = np.linalg.norm(v, axis=-1)
    half = 0.5 * ang
    # sin(half)/ang with its series near zero
    k = np.where(ang > 1e-8, np.sin(half) / np.where(ang > 1e-8, ang, 1.0), 0.5 - ang ** 2 / 48.0)
    return np.concatenate([np.cos(half)[..., None], v * k[..., None]], axis=-1)


def quaternion_to_rotation_vector(q):
    """Rotation vector (rad) of unit quaternions, angle in [0, pi]."""
    q = np.asarray(q, float)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    vn = np.linalg.norm(q[..., 1:], axis=-1)
    ang = 2.0 * np.arctan2(vn, q[..., 0])
    k = np.where(vn > 1e-12, ang / np.where(vn > 1e-12, vn, 1.0), 2.0)
    return q[..., 1:] * k[..., None]


def slerp(q0, q1, u):
    """Spherical linear interpolation between unit quaternions, u in [0, 1]."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    u = np.asarray(u, float)
    dot = np.sum(q0 * q1, axis=-1)
    q1 = q1 * np.where(dot < 0, -1.0, 1.0)[..., None]
    conj0 = q0 * np.array([1.0, -1.0, -1.0, -1.0])
    rel = quaternion_multiply(conj0, q1)
    return quaternion_multiply(q0, rotation_vector_to_quaternion(
        quaternion_to_rotation_vector(rel) * u[..., None]))


def rotation_angle(R_a, R_b=None):
    """Angle (rad, in [0, pi]) of the rotation R_a^T R_b (of R_a alone when R_b is None),
    matrices (...,3,3): atan2 of the skew part's norm and (trace - 1)/2, exact for small
    angles too (the arccos of the trace alone loses them)."""
    R = np.asarray(R_a, float)
    if R_b is not None:
        R = np.swapaxes(R, -1, -2) @ np.asarray(R_b, float)
    s = 0.5 * np.linalg.norm(np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                                       R[..., 1, 0] - R[..., 0, 1]], axis=-1), axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(s, c)


def skew(v):
    """Skew-symmetric matrices [v x] of vectors (...,3)."""
    v = np.asarray(v, float)
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S
