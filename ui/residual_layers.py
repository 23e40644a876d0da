"""An adjustment output folder on the map: residual vectors (exaggeration in the layer
name, colour by normalized residual |w|, rejected observations marked), the adjusted
points with the check-point errors, each strip's corrected trajectory coloured by its
attitude correction; and the readers the dock uses (summary, residual per observation)."""

import json
import os

import numpy as np
from qgis.core import QgsGraduatedSymbolRenderer, QgsLineSymbol, QgsRendererRange, QgsVectorLayer
from qgis.PyQt.QtCore import QCoreApplication

from ..processing.compat import FIELD_DOUBLE, FIELD_INT, FIELD_STRING
from ..processing.layer_outputs import apply_style

def tr(text):
    return QCoreApplication.translate("ThreeLine", text)


def read_summary(folder):
    """summary.json of an adjustment folder, with the boresight and its sigma of
    calibration.json (deg) added."""
    with open(os.path.join(folder, "summary.json"), encoding="utf-8") as f:
        s = json.load(f)
    cal = os.path.join(folder, "calibration.json")
    if os.path.isfile(cal):
        with open(cal, encoding="utf-8") as f:
            c = json.load(f)
        s["boresight_deg"] = c.get("boresight_deg")
        s["boresight_sigma_deg"] = c.get("boresight_sigma_deg")
    return s


def read_residuals(folder):
    """{(strip, point, channel): {"v_line", "v_sample", "v_px", "w", "status"}} of
    residuals.gpkg (w: the larger |w| of line and sample, NaN when not tested). One
    SQL query (a GeoPackage is SQLite; feature by feature through OGR is slower)."""
    import sqlite3
    path = os.path.join(folder, "residuals.gpkg")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: no residuals.gpkg in the adjustment folder")
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        rows = con.execute("SELECT strip, point, channel, v_line_px, v_sample_px, v_px, w_line, w_sample, status "
                           "FROM residuals").fetchall()
    finally:
        con.close()
    out = {}
    for strip, point, channel, vl, vs, v, wl, ws, status in rows:
        w = [abs(x) for x in (wl, ws) if x is not None]
        out[(strip, point, channel)] = {"v_line": vl, "v_sample": vs, "v_px": v,
                                        "w": max(w) if w else float("nan"), "status": status}
    return out


def observations_sorted(residuals):
    """[(key, entry)] by decreasing normalized residual (untested last)."""
    return sorted(residuals.items(), key=lambda kv: -(kv[1]["w"] if np.isfinite(kv[1]["w"]) else -1.0))


def residual_layer(folder):
    """residuals.gpkg with the plugin's residual style (styles/residuals.qml, the one the
    Processing outputs use): arrows coloured by |w|, rejected ones red, the exaggeration
    in the legend and in the layer name."""
    path = os.path.join(folder, "residuals.gpkg")
    layer = QgsVectorLayer(path + "|layername=residuals", tr("Residuals"), "ogr")
    apply_style(layer, "residuals")
    return layer


def points_layer(session, folder, crs):
    """points.csv (the adjusted points, a posteriori sigmas, rays) as a point layer;
    points of the mission's ground_points.csv carry their error in object space,
    adjusted minus surveyed (dx, dy, dz, m): for check points the check-point error."""
    from qgis.core import QgsCategorizedSymbolRenderer, QgsMarkerSymbol, QgsRendererCategory
    from ..core.io.ground_points_io import read_ground_points
    pts = read_ground_points(os.path.join(folder, "points.csv"), roles=None, extra_columns=("rays",))
    from .mission_layers import memory_layer, point_feature
    names = ["id", "role", "rays", "sigma_x", "sigma_y", "sigma_z", "dx", "dy", "dz", "d_xy"]
    layer = memory_layer("PointZ", tr("Adjusted points"), crs,
                         [(n, FIELD_STRING if n in ("id", "role") else
                           (FIELD_INT if n == "rays" else FIELD_DOUBLE)) for n in names])
    ref = session.mission.ground_points
    feats = []
    for i, pid in enumerate(pts.ids):
        f = point_feature(layer, pts.xyz[i], pid, pts.role[i])
        f["rays"] = int(pts.extra["rays"][i])
        f["sigma_x"], f["sigma_y"], f["sigma_z"] = (float(v) for v in pts.sigma[i])
        if pid in ref:
            d = pts.xyz[i] - ref.xyz[ref.index(pid)]
            f["dx"], f["dy"], f["dz"] = (float(v) for v in d)
            f["d_xy"] = float(np.hypot(d[0], d[1]))
        feats.append(f)
    layer.dataProvider().addFeatures(feats)
    cats = []
    for role, colour in (("control", "#e31a1c"), ("check", "#1f78b4"), ("tie", "#ff7f00"), ("new", "#6a3d9a")):
        cats.append(QgsRendererCategory(role, QgsMarkerSymbol.createSimple(
            {"name": "circle", "color": colour, "size": "1.8"}), tr(role)))
    layer.setRenderer(QgsCategorizedSymbolRenderer("role", cats))
    return layer


def check_error_layer(points, exaggeration=100.0):
    """The check points' object-space errors as arrows (surveyed -> adjusted, times
    ``exaggeration``, in the layer name)."""
    from qgis.core import QgsFeature, QgsField, QgsGeometry, QgsPointXY, QgsSingleSymbolRenderer
    layer = QgsVectorLayer("LineString", tr("Check point errors (x {0:g})").format(exaggeration), "memory")
    layer.setCrs(points.crs())
    layer.dataProvider().addAttributes([QgsField("id", FIELD_STRING), QgsField("d_xy", FIELD_DOUBLE),
                                        QgsField("dz", FIELD_DOUBLE)])
    layer.updateFields()
    feats = []
    for p in points.getFeatures():
        if p["role"] != "check" or p["dx"] is None:
            continue
        a = p.geometry().asPoint()
        ref = QgsPointXY(a.x() - p["dx"], a.y() - p["dy"])
        tip = QgsPointXY(ref.x() + exaggeration * p["dx"], ref.y() + exaggeration * p["dy"])
        f = QgsFeature(layer.fields())
        f.setGeometry(QgsGeometry.fromPolylineXY([ref, tip]))
        f["id"], f["d_xy"], f["dz"] = p["id"], p["d_xy"], p["dz"]
        feats.append(f)
    layer.dataProvider().addFeatures(feats)
    sym = QgsLineSymbol.createSimple({"color": "#1f78b4", "width": "0.8"})
    layer.setRenderer(QgsSingleSymbolRenderer(sym))
    return layer


def trajectory_layer(session, folder, crs):
    """Each strip's corrected trajectory as line segments coloured by the size of
    the attitude correction (corrected minus stored angles, deg)."""
    from qgis.core import QgsFeature, QgsField, QgsGeometry, QgsPointXY
    layer = QgsVectorLayer("LineString", tr("Attitude correction"), "memory")
    layer.setCrs(crs)
    layer.dataProvider().addAttributes([QgsField("strip", FIELD_STRING), QgsField("time", FIELD_DOUBLE),
                                        QgsField("correction_deg", FIELD_DOUBLE)])
    layer.updateFields()
    feats = []
    for s in session.strip_names:
        ser = session.attitude_series(folder, s)
        if ser is None:
            continue
        t, d, xyz = ser["time"], ser["correction_deg"], ser["xyz"]
        mag = np.linalg.norm(d, axis=1)
        for i in range(len(t) - 1):
            f = QgsFeature(layer.fields())
            f.setGeometry(QgsGeometry.fromPolylineXY([QgsPointXY(*xyz[i, :2]), QgsPointXY(*xyz[i + 1, :2])]))
            f["strip"], f["time"], f["correction_deg"] = s, float(t[i]), float(mag[i])
            feats.append(f)
    layer.dataProvider().addFeatures(feats)
    if feats:
        vals = np.array([f["correction_deg"] for f in feats])
        edges = np.linspace(vals.min(), vals.max() + 1e-12, 6)
        colours = ["#2c7bb6", "#abd9e9", "#ffffbf", "#fdae61", "#d7191c"]
        ranges = []
        for i in range(5):
            sym = QgsLineSymbol.createSimple({"color": colours[i], "width": "1.2"})
            ranges.append(QgsRendererRange(float(edges[i]), float(edges[i + 1]), sym,
                                           "{:.4f} – {:.4f} deg".format(edges[i], edges[i + 1])))
        layer.setRenderer(QgsGraduatedSymbolRenderer("correction_deg", ranges))
    return layer
