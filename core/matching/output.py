"""Files written by the tie-point step.

- measurements.csv (docs/formats.md, section 5) with ``source=tie`` (tie points) and
  ``source=auto`` (detected targets), via core.io.measurements_io;
- a GeoPackage point layer of the tie points for QGIS: the approximate ground
  position from the prediction (mission CRS, x, y and ellipsoidal z as attributes),
  with id, reference strip, number of rays;
- the coverage map per strip: the grid of cells of the reference channel with their
  state (0 no texture, 1 textured but not matched, 2 tie point with two rays, 3 with
  three or more), as a single-band GeoTIFF in image geometry (cell rows = line
  blocks, columns = detector blocks; no georeferencing: it is the strip's own raster
  grid, ``cell`` px per cell, written in the metadata) and as a colour PNG.
"""
from __future__ import annotations

import os

import cv2
import numpy as np
from osgeo import gdal, ogr

from ..geodesy.crs import spatial_reference
from ..io.gpkg import write_layer
from ..io.layer_styles import style_qml
from ..io.measurements_io import Measurements, write_measurements

gdal.UseExceptions()

# BGR colours of the coverage states for the PNG
COVERAGE_COLOURS = {0: (90, 90, 90), 1: (40, 40, 220), 2: (40, 200, 240), 3: (60, 180, 60)}
COVERAGE_NAMES = {0: "no texture", 1: "not matched", 2: "two rays", 3: "three or more rays"}


def write_measurements_csv(path, *parts):
    """Concatenate Measurements (tie and auto) and write documented measurements.csv."""
    m = Measurements.concatenate([p for p in parts if p is not None and len(p)])
    write_measurements(path, m)
    return path


def write_tie_point_layer(path, tie_points, mission, layer="tie_points"):
    """GeoPackage point layer of the tie points in the mission CRS (points without a
    finite ground position left out)."""
    crs = mission.mission_crs()
    xyz = crs.m_to_crs(tie_points.ground_m) if len(tie_points.ids) else np.zeros((0, 3))
    ok = np.isfinite(xyz).all(axis=1)
    return write_layer(path, layer, spatial_reference(mission.crs), ogr.wkbPoint, xyz[ok, None, :2],
                       [("id", "str", np.asarray(tie_points.ids, object)[ok]),
                        ("strip", "str", np.asarray(tie_points.strip, object)[ok]),
                        ("rays", "int", np.asarray(tie_points.rays)[ok]), ("z", "real", xyz[ok, 2])],
                       style=("tie_points", style_qml("tie_points"), "tie points by their number of rays"))


def write_coverage(folder, tie_points, prefix="coverage"):
    """Coverage GeoTIFF and PNG per strip in ``folder``; returns {strip: (tif, png)}."""
    os.makedirs(folder, exist_ok=True)
    out = {}
    for strip, cov in tie_points.coverage.items():
        tif = os.path.join(folder, f"{prefix}_{strip}.tif")
        png = os.path.join(folder, f"{prefix}_{strip}.png")
        ds = gdal.GetDriverByName("GTiff").Create(tif, cov.shape[1], cov.shape[0], 1, gdal.GDT_Byte)
        band = ds.GetRasterBand(1)
        band.WriteArray(cov)
        # a colour table and class names: QGIS shows the states as a paletted layer with a legend
        table = gdal.ColorTable()
        for k, (b_, g_, r_) in COVERAGE_COLOURS.items():
            table.SetColorEntry(k, (r_, g_, b_, 255))
        band.SetRasterColorTable(table)
        band.SetRasterColorInterpretation(gdal.GCI_PaletteIndex)
        band.SetCategoryNames([COVERAGE_NAMES.get(k, "") for k in range(max(COVERAGE_NAMES) + 1)])
        ds.SetMetadata({"cell_px": str(tie_points.cell), "strip": str(strip),
                        "states": "; ".join(f"{k}={v}" for k, v in COVERAGE_NAMES.items())})
        ds.FlushCache()
        ds = None
        rgb = np.zeros(cov.shape + (3,), np.uint8)
        for k, col in COVERAGE_COLOURS.items():
            rgb[cov == k] = col
        scale = max(1, int(np.ceil(400 / max(cov.shape))))
        rgb = cv2.resize(rgb, (cov.shape[1] * scale, cov.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
        cv2.imwrite(png, rgb)
        out[strip] = (tif, png)
    return out


def coverage_summary(tie_points):
    """{strip: {state name: number of cells}}."""
    return {s: {COVERAGE_NAMES[k]: int(np.sum(c == k)) for k in COVERAGE_NAMES}
            for s, c in tie_points.coverage.items()}


def write_tie_point_outputs(tie_points, mission, folder, auto=None):
    """measurements.csv, tie_points.gpkg and the coverage maps in ``folder``."""
    os.makedirs(folder, exist_ok=True)
    paths = {"measurements": write_measurements_csv(os.path.join(folder, "measurements.csv"),
                                                    tie_points.measurements, auto),
             "gpkg": write_tie_point_layer(os.path.join(folder, "tie_points.gpkg"), tie_points, mission)}
    paths["coverage"] = write_coverage(folder, tie_points)
    return paths
