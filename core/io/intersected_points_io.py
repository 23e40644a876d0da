"""Outputs of threeline:intersect (docs/formats.md, section 5, "Intersected points").

* intersected points: ``id,x,y,z,sigma_x,sigma_y,sigma_z,rays,rmse_px`` in the mission
  CRS (sigmas propagated from the measurement sigmas, CRS units; ``rays`` the rays used;
  ``rmse_px`` the RMS per image coordinate of their residuals, original strip pixels);
* per-ray residuals (an addition): ``id,strip,channel,line,sample,residual_line_px,
  residual_sample_px,rejected,w_line,w_sample`` (line, sample: the measurement in the
  original strip; residual = computed - observed; rejected 0/1; w: normalized
  residuals of the blunder test, empty where the point has fewer than 3 rays).

Both are written without comment lines so that QGIS's delimited-text provider opens
them as they are.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .csv_table import read_csv, write_csv

POINT_HEADER = ("id", "x", "y", "z", "sigma_x", "sigma_y", "sigma_z", "rays", "rmse_px")
RESIDUAL_HEADER = ("id", "strip", "channel", "line", "sample", "residual_line_px", "residual_sample_px",
                   "rejected", "w_line", "w_sample")


@dataclass
class IntersectedPoints:
    """``ids`` (N,) str, ``xyz`` (N,3) and ``sigma`` (N,3) mission CRS, ``rays`` (N,) int,
    ``rmse_px`` (N,)."""

    ids: np.ndarray
    xyz: np.ndarray
    sigma: np.ndarray
    rays: np.ndarray
    rmse_px: np.ndarray

    def __len__(self):
        return len(self.ids)


def write_intersected_points(path, p: IntersectedPoints):
    """Write the intersected points CSV atomically (coordinates and sigmas with
    round-trip precision: the CRS may be geographic)."""
    write_csv(path, list(POINT_HEADER),
              [list(p.ids), *np.asarray(p.xyz, float).reshape(-1, 3).T, *np.asarray(p.sigma, float).reshape(-1, 3).T,
               np.asarray(p.rays, np.int64), np.asarray(p.rmse_px, float)],
              formats={"rmse_px": ".4f"})


def read_intersected_points(path) -> IntersectedPoints:
    """Read an intersected points CSV strictly."""
    t = read_csv(path, required=POINT_HEADER, text=("id",), min_rows=0)
    return IntersectedPoints(t["id"], np.column_stack([t["x"], t["y"], t["z"]]).reshape(-1, 3),
                             np.column_stack([t["sigma_x"], t["sigma_y"], t["sigma_z"]]).reshape(-1, 3),
                             t["rays"].astype(np.int64), t["rmse_px"])


def write_ray_residuals(path, ids, strip, channel, line, sample, v, w, rejected):
    """Write the per-ray residuals CSV atomically; ``v``, ``w`` (N,2); NaN (a ray of an
    id left out; w of an untested ray) is written as an empty cell."""
    v, w = np.asarray(v, float).reshape(-1, 2), np.asarray(w, float).reshape(-1, 2)

    def opt(a, fmt):
        return ["" if not np.isfinite(x) else format(float(x), fmt) for x in a]

    write_csv(path, list(RESIDUAL_HEADER),
              [list(ids), list(strip), list(channel), np.asarray(line, float), np.asarray(sample, float),
               opt(v[:, 0], ".4f"), opt(v[:, 1], ".4f"), np.asarray(rejected, bool).astype(np.int64),
               opt(w[:, 0], ".3f"), opt(w[:, 1], ".3f")],
              formats={"line": ".4f", "sample": ".4f"})
