"""System calibration and per-strip GPS/INS corrections (docs/formats.md, section 3, paper eq. 2/3)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .attitude_models import attitude_correction_from_keys

INS_TERMS = ("r0", "p0", "h0", "r1", "p1", "h1")


@dataclass
class StripCorrection:
    """Per-strip corrections of the stored trajectory.

    ``ins``: offsets r0, p0, h0 (rad) and drifts r1, p1, h1 (rad/s) added to roll, pitch,
    heading: ``r' = r + r0 + r1 (t - t_ref)`` (paper eq. 2). ``gps_d0`` (m) and
    ``gps_d1`` (m/s), in the m frame, added to the antenna position.
    ``extra``: keys of other models (orientation fixes, polynomials) kept verbatim.
    """

    t_ref: float = 0.0
    ins: dict = field(default_factory=lambda: {k: 0.0 for k in INS_TERMS})
    gps_d0: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gps_d1: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ins_sigma: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def attitude_correction(self, t):
        """(N,3) roll/pitch/heading corrections (rad) at times t."""
        dt = np.asarray(t, float) - self.t_ref
        g = self.ins.get
        out = np.stack([g("r0", 0.0) + g("r1", 0.0) * dt,
                        g("p0", 0.0) + g("p1", 0.0) * dt,
                        g("h0", 0.0) + g("h1", 0.0) * dt], axis=-1)
        if "orientation_fixes" in self.extra or "polynomial" in self.extra:
            # models beyond eq. 2 (polynomials, orientation fixes; core/geometry/attitude_models.py)
            out = out + attitude_correction_from_keys(self.extra, t).reshape(out.shape)
        return out

    def gps_correction(self, t):
        """(N,3) antenna position correction in m (metres) at times t."""
        dt = np.asarray(t, float)[..., None] - self.t_ref
        return np.asarray(self.gps_d0, float) + np.asarray(self.gps_d1, float) * dt


@dataclass
class Calibration:
    """Result of a system calibration (layout of ``calibration.json``, angles in rad).

    ``boresight``: (bw, bp, bk) of R_c^b; lever arms in b (m); ``strips`` maps strip
    name -> StripCorrection; ``camera``: overrides of interior orientation
    (``focal_length_mm``, ``principal_point_mm``); ``parameters``: status strings
    ("estimated", "fixed", "constrained <sigma>").
    """

    boresight: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lever_arm_camera: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lever_arm_gps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    boresight_sigma: np.ndarray | None = None
    strips: dict = field(default_factory=dict)
    camera: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
