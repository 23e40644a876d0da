"""measurements.csv (docs/formats.md, section 5) <-> :class:`Measurements`.

``id,strip,channel,line,sample,sigma_px`` (pixel coordinates 0-based, centre of the
first pixel at 0; sigma optional, default 0.3 px) and optional ``source`` in manual,
auto, tie, truth (default manual). ``strip`` is the strip's name.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .csv_table import read_csv, write_csv

SOURCES = ("manual", "auto", "tie", "truth")
DEFAULT_SIGMA_PX = 0.3
DEFAULT_SOURCE = "manual"


@dataclass
class Measurements:
    """Image observations. ``ids``, ``strip``, ``channel``, ``source`` (N,) str;
    ``line``, ``sample``, ``sigma_px`` (N,) float; ``files`` (N,) path of the file each
    row came from and ``lines`` (N,) its physical line (None when built in memory)."""

    ids: np.ndarray
    strip: np.ndarray
    channel: np.ndarray
    line: np.ndarray
    sample: np.ndarray
    sigma_px: np.ndarray | None = None
    source: np.ndarray | None = None
    files: np.ndarray | None = None
    lines: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.ids)
        self.ids = np.asarray(self.ids, dtype=object)
        self.strip = np.asarray(self.strip, dtype=object)
        self.channel = np.asarray(self.channel, dtype=object)
        self.line = np.asarray(self.line, float)
        self.sample = np.asarray(self.sample, float)
        self.sigma_px = (np.full(n, DEFAULT_SIGMA_PX) if self.sigma_px is None
                         else np.broadcast_to(np.asarray(self.sigma_px, float), (n,)).copy())
        self.source = (np.full(n, DEFAULT_SOURCE, dtype=object) if self.source is None
                       else np.asarray(self.source, dtype=object))
        for k in ("strip", "channel", "line", "sample", "sigma_px", "source"):
            if len(getattr(self, k)) != n:
                raise ValueError(f"measurements: {k} has {len(getattr(self, k))} rows, ids has {n}")

    def __len__(self):
        return len(self.ids)

    def subset(self, mask) -> "Measurements":
        return Measurements(self.ids[mask], self.strip[mask], self.channel[mask], self.line[mask],
                            self.sample[mask], self.sigma_px[mask], self.source[mask],
                            None if self.files is None else self.files[mask],
                            None if self.lines is None else self.lines[mask])

    @classmethod
    def empty(cls):
        return cls([], [], [], [], [])

    @staticmethod
    def concatenate(items) -> "Measurements":
        items = list(items)
        if not items:
            return Measurements.empty()
        n = [len(m) for m in items]

        def cat(k, dtype):
            return np.concatenate([np.asarray(getattr(m, k), dtype) for m in items]) if sum(n) else \
                np.array([], dtype)

        files = np.concatenate([m.files if m.files is not None else np.full(len(m), None, object)
                                for m in items]) if sum(n) else None
        lines = np.concatenate([m.lines if m.lines is not None else np.zeros(len(m), np.int64)
                                for m in items]) if sum(n) else None
        return Measurements(cat("ids", object), cat("strip", object), cat("channel", object),
                            cat("line", float), cat("sample", float), cat("sigma_px", float),
                            cat("source", object), files, lines)


def read_measurements(path, allow_duplicates=False) -> Measurements:
    """Read measurements.csv strictly: sigma_px must be positive, source one of
    manual/auto/tie/truth, the same (strip, id, channel) only once (unless
    ``allow_duplicates``, used by validation, which reports them itself)."""
    t = read_csv(path, required=("id", "strip", "channel", "line", "sample"),
                 optional=("sigma_px", "source"), text=("id", "strip", "channel", "source"),
                 defaults={"sigma_px": DEFAULT_SIGMA_PX, "source": DEFAULT_SOURCE}, min_rows=0)
    sig = t["sigma_px"]
    if np.any(sig <= 0):
        i = int(np.argmax(sig <= 0))
        raise t.error(i, "sigma_px", f"sigma_px must be positive, got {sig[i]!r}")
    src = t["source"]
    seen = {}
    for i in range(len(t)):
        if src[i] not in SOURCES:
            raise t.error(i, "source", f"source '{src[i]}' is not one of " + ", ".join(SOURCES))
        key = (t["strip"][i], t["id"][i], t["channel"][i])
        if key in seen and not allow_duplicates:
            raise t.error(i, "id", f"point '{key[1]}' measured twice in strip '{key[0]}' channel "
                          f"'{key[2]}' (first on line {seen[key]})")
        seen[key] = int(t.lines[i])
    return Measurements(t["id"], t["strip"], t["channel"], t["line"], t["sample"], sig, src,
                        np.full(len(t), path, dtype=object), t.lines)


def write_measurements(path, m: Measurements, with_source=True):
    """Write measurements.csv atomically (with the ``source`` column by default)."""
    header = ["id", "strip", "channel", "line", "sample", "sigma_px"]
    cols = [list(m.ids), list(m.strip), list(m.channel), m.line, m.sample, m.sigma_px]
    if with_source:
        header.append("source")
        cols.append(list(m.source))
    write_csv(path, header, cols)
