"""Unknowns of the adjustment and their status (docs/formats.md, section 3, calibration.json).

Every scalar parameter is *estimated* (free), *constrained* (a pseudo-observation
``value - prior = 0`` with an a priori sigma) or *fixed* (kept at its prior). Values are
in core units: radians, rad/s (and rad/s^k for polynomial terms), metres, mm for the
camera's focal-plane quantities. Parameters are grouped in blocks (boresight, one
attitude model per strip, GPS terms per strip, lever arm, camera self-calibration);
the object points are handled separately by the bundle (Schur complement).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ESTIMATED = "estimated"
CONSTRAINED = "constrained"
FIXED = "fixed"


@dataclass
class ParameterBlock:
    """A group of scalar unknowns.

    ``name``: block key (e.g. ``boresight``, ``strip01.attitude``); ``labels``: one
    name per scalar, used in calibration.json ``parameters`` (``strip01.r0``);
    ``prior``: a priori values; ``sigma``: a priori sigmas, ``inf`` = estimated,
    0 = fixed, otherwise constrained; ``value``: current estimate; ``unit``: one
    display unit per scalar ("rad", "rad/s", "m", "mm", "1/mm^2"...).
    """

    name: str
    labels: list
    prior: np.ndarray
    sigma: np.ndarray
    unit: list = field(default_factory=list)
    value: np.ndarray | None = None

    def __post_init__(self):
        self.prior = np.asarray(self.prior, float).ravel().copy()
        n = self.prior.size
        self.sigma = np.broadcast_to(np.asarray(self.sigma, float), (n,)).copy()
        if len(self.labels) != n:
            raise ValueError(f"parameter block {self.name}: {len(self.labels)} labels for {n} values")
        if np.any(self.sigma < 0) or np.any(np.isnan(self.sigma)):
            raise ValueError(f"parameter block {self.name}: a priori sigmas must be >= 0 or inf")
        self.value = self.prior.copy() if self.value is None else np.asarray(self.value, float).ravel().copy()
        if not self.unit:
            self.unit = [""] * n
        elif isinstance(self.unit, str):
            self.unit = [self.unit] * n

    @property
    def size(self):
        return self.prior.size

    @property
    def free(self):
        """Mask of the scalars that are unknowns (estimated or constrained)."""
        return self.sigma > 0

    def status(self, i) -> str:
        s = self.sigma[i]
        if s == 0:
            return FIXED
        if np.isinf(s):
            return ESTIMATED
        return CONSTRAINED


class ParameterSet:
    """Ordered blocks; maps the free scalars to columns of the reduced normal system."""

    def __init__(self, blocks=()):
        self.blocks: dict[str, ParameterBlock] = {}
        for b in blocks:
            self.add(b)

    def add(self, block: ParameterBlock) -> ParameterBlock:
        if block.name in self.blocks:
            raise ValueError(f"parameter block {block.name} defined twice")
        self.blocks[block.name] = block
        self._index()
        return block

    def __contains__(self, name):
        return name in self.blocks

    def __getitem__(self, name) -> ParameterBlock:
        return self.blocks[name]

    def get(self, name):
        return self.blocks.get(name)

    def _index(self):
        self.columns = {}
        col = 0
        labels = []
        for b in self.blocks.values():
            c = np.full(b.size, -1, np.int64)
            f = b.free
            c[f] = col + np.arange(f.sum())
            col += int(f.sum())
            self.columns[b.name] = c
            labels += [lab for lab, ff in zip(b.labels, f) if ff]
        self.n_free = col
        self.free_labels = labels

    def refresh(self):
        """Recompute the column map after a block's sigmas changed."""
        self._index()

    def cols(self, name) -> np.ndarray:
        """Columns (-1 where fixed) of the scalars of block ``name``."""
        return self.columns[name]

    def free_vector(self, what="value") -> np.ndarray:
        out = np.empty(self.n_free)
        for b in self.blocks.values():
            c = self.columns[b.name]
            f = c >= 0
            out[c[f]] = getattr(b, what)[f]
        return out

    def apply_step(self, delta):
        """Add ``delta`` (n_free,) to the free scalars."""
        for b in self.blocks.values():
            c = self.columns[b.name]
            f = c >= 0
            b.value[f] += delta[c[f]]

    def snapshot(self):
        return {k: b.value.copy() for k, b in self.blocks.items()}

    def restore(self, snap):
        for k, v in snap.items():
            self.blocks[k].value = v.copy()

    def prior_terms(self):
        """(columns, sigmas) of the constrained scalars (pseudo-observations)."""
        cols, sig, prior, val = [], [], [], []
        for b in self.blocks.values():
            c = self.columns[b.name]
            m = (c >= 0) & np.isfinite(b.sigma)
            cols.append(c[m]), sig.append(b.sigma[m]), prior.append(b.prior[m]), val.append(b.value[m])
        cat = np.concatenate
        return (cat(cols).astype(np.int64) if cols else np.zeros(0, np.int64),
                cat(sig) if sig else np.zeros(0), cat(prior) if prior else np.zeros(0),
                cat(val) if val else np.zeros(0))

    def status_strings(self) -> dict:
        """calibration.json ``parameters``: label -> "estimated" | "fixed" |
        "constrained <sigma>" (sigma in the file's units: deg, deg/s, m, mm)."""
        out = {}
        for b in self.blocks.values():
            for i, lab in enumerate(b.labels):
                st = b.status(i)
                if st == CONSTRAINED:
                    st = f"{CONSTRAINED} {file_units(b.sigma[i], b.unit[i]):.6g}"
                out[lab] = st
        return out

    def labels_of_columns(self):
        return list(self.free_labels)


def file_units(value, unit):
    """Convert a core-unit value to the unit used in files (rad -> deg, rad/s -> deg/s)."""
    if unit.startswith("rad"):
        return float(np.degrees(value))
    return float(value)


def file_unit_name(unit):
    return unit.replace("rad", "deg") if unit.startswith("rad") else unit
