#!/usr/bin/env python3
"""PNGs of the products as QGIS draws them, for docs/rectify.md and docs/ortho.md.

``make screenshots`` (QGIS_ENV: offscreen Qt, throwaway profile) runs
``.venv/bin/python scripts/product_screenshots.py``: a ``mini`` mission is simulated into
``build/screens/mission`` (or ``--mission`` is taken), the forward, nadir and backward
channels of its first strip are rectified (``core.products.rectify.rectify``, true
calibration, default plane and pixel), the nadir ortho is made on the truth DEM
(``core.products.ortho.ortho``) and, with ``--dtm match`` (default), the strip's DTM by
``core.products.dtm.dtm``; all of it under ``build/screens``. QGIS's own renderer
(``QgsMapRendererCustomPainterJob``, map in the mission CRS) then writes into ``--img``
(default docs/img):

* ``rectify_over_base.png``: the truth ortho (base layer), the rectified nadir image at
  60 % opacity, the ground control (triangles) and check points (circles);
* ``rectify_rotated_grid.png``: over the base, the outline of the rotated grid (the four
  corners of the GeoTIFF's geotransform) and the data outline of each channel (alpha band);
* ``ortho_dtm.png``: swipe, left of the line (through the middle of the DTM) the ortho,
  right of it the DTM (colour ramp over its hillshade, ``gdal.DEMProcessing``).

The numeric check printed (and asserted by tests/integration/test_product_screenshots.py):
for each rectified channel the bounding box of its geotransform corners against
``QgsRasterLayer.extent()`` (QGIS reads a rotated grid through a warped VRT), and the value
QGIS identifies at each ground point against GDAL's pixel at the inverse geotransform.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from threeline_path import REPO, import_threeline  # noqa: E402

CHANNELS = ("forward", "nadir", "backward")
CHANNEL_COLOURS = {"forward": "#1f77b4", "nadir": "#2ca02c", "backward": "#d62728"}
GRID_COLOUR = "#ffbf00"


# ------------------------------------------------------------------ products (core)
def product_paths(mission, work, dtm="match"):
    """{name: path} of the products :func:`make_products` writes under ``work``."""
    out = {ch: os.path.join(work, "rectified", ch + ".tif") for ch in CHANNELS}
    out["ortho"] = os.path.join(work, "ortho", "nadir.tif")
    out["dtm"] = os.path.join(work, "dtm", "dtm.tif") if dtm == "match" else os.path.join(mission, "truth", "dem.tif")
    return out


def make_products(mission, work, dtm="match", progress=None):
    """The rasters the pictures show, under ``work``: ``rectified/<channel>.tif``,
    ``ortho/nadir.tif`` (on the truth DEM) and ``dtm/dtm.tif`` (``dtm="match"``:
    threeline:dtm with the true calibration; ``"truth"``: the truth DEM itself).
    Returns {name: path}."""
    from threeline.core.products.ortho import ortho
    from threeline.core.products.rectify import rectify

    truth = os.path.join(mission, "truth")
    calibration = os.path.join(truth, "calibration.json")
    out = product_paths(mission, work, dtm)
    for name in (*CHANNELS, "ortho", "dtm"):
        os.makedirs(os.path.dirname(out[name]), exist_ok=True)
    for ch in CHANNELS:
        rectify(mission, out[ch], channel=ch, calibration=calibration, progress=progress)
    ortho(mission, out["ortho"], os.path.join(truth, "dem.tif"), calibration=calibration, progress=progress)
    if dtm == "match":
        from threeline.core.products.dtm import dtm as run_dtm
        run_dtm(mission, out["dtm"], calibration=calibration, progress=progress)
    return out


def hillshade(dem, output):
    """Hillshade (GDAL's default sun: azimuth 315 deg, altitude 45 deg) of band 1 of ``dem``."""
    from osgeo import gdal
    gdal.DEMProcessing(output, dem, "hillshade", computeEdges=True, format="GTiff")
    return output


def gt_corners(path):
    """Mission-CRS (x, y) (4, 2) of the outer corners of a raster's geotransform
    (pixel-is-area), in ring order."""
    import numpy as np
    from osgeo import gdal
    ds = gdal.Open(path)
    gt, w, h = ds.GetGeoTransform(), ds.RasterXSize, ds.RasterYSize
    c = np.array([(0, 0), (w, 0), (w, h), (0, h)], float)
    return np.column_stack([gt[0] + c[:, 0] * gt[1] + c[:, 1] * gt[2], gt[3] + c[:, 0] * gt[4] + c[:, 1] * gt[5]])


def data_outline(path, factor=8):
    """WKT polygon (mission CRS) of the largest opaque region of a raster's alpha band,
    traced (``gdal.Polygonize``) on a copy reduced ``factor`` times."""
    from osgeo import gdal, ogr
    ds = gdal.Open(path)
    small = gdal.Translate("", ds, format="MEM", bandList=[ds.RasterCount], resampleAlg="nearest",
                           width=max(2, ds.RasterXSize // factor), height=max(2, ds.RasterYSize // factor))
    src = ogr.GetDriverByName("Memory").CreateDataSource("")   # held: the layer dies with it
    layer = src.CreateLayer("outline")
    layer.CreateField(ogr.FieldDefn("v", ogr.OFTInteger))
    band = small.GetRasterBand(1)
    gdal.Polygonize(band, band, layer, 0)
    polys = [f.GetGeometryRef().Clone() for f in layer if f.GetField("v") > 0]
    return max(polys, key=lambda g: g.GetArea()).ExportToWkt() if polys else None


# ------------------------------------------------------------------ QGIS layers
def _crs(mission):
    from qgis.core import QgsCoordinateReferenceSystem
    from threeline.core.io.mission_io import load_mission
    m = load_mission(mission, open_images=False)
    return QgsCoordinateReferenceSystem.fromWkt(m.mission_crs().wkt()), m


def grey_range(path, lo=2.0, hi=98.0):
    """(lo, hi) percentiles of band 1's opaque pixels (alpha band or nodata respected)."""
    import numpy as np
    from osgeo import gdal
    ds = gdal.Open(path)
    band = ds.GetRasterBand(1)
    ovr = band.GetOverview(band.GetOverviewCount() - 1) if band.GetOverviewCount() else band
    v = ovr.ReadAsArray().astype(float)
    if ds.RasterCount == 2:
        a = ds.GetRasterBand(2)
        a = a.GetOverview(a.GetOverviewCount() - 1) if a.GetOverviewCount() else a
        v = v[a.ReadAsArray() > 0]
    elif band.GetNoDataValue() is not None:
        v = v[v != band.GetNoDataValue()]
    return tuple(float(x) for x in np.percentile(v, [lo, hi]))


def raster_layer(path, name, opacity=1.0, stretch=None):
    """A grey raster layer; ``stretch`` (lo, hi) a fixed linear stretch (one for images
    compared with each other), else the layer's 2-98 % cumulative cut."""
    from qgis.core import QgsContrastEnhancement, QgsRasterLayer, QgsRasterMinMaxOrigin
    layer = QgsRasterLayer(path, name)
    if not layer.isValid():
        raise RuntimeError(f"{path}: QGIS does not open the raster")
    layer.setContrastEnhancement(QgsContrastEnhancement.ContrastEnhancementAlgorithm.StretchToMinimumMaximum,
                                 QgsRasterMinMaxOrigin.Limits.CumulativeCut)
    if stretch is not None:
        ce = layer.renderer().contrastEnhancement()
        ce.setMinimumValue(stretch[0])
        ce.setMaximumValue(stretch[1])
    if layer.bandCount() == 2 and hasattr(layer.renderer(), "setAlphaBand"):
        layer.renderer().setAlphaBand(2)
    layer.renderer().setOpacity(opacity)
    return layer


def dtm_layer(path, name, opacity):
    """Band 1 of a DTM with a colour ramp (blue-green-yellow-brown) over its 2-98 % range."""
    import numpy as np
    from osgeo import gdal
    from qgis.core import QgsColorRampShader, QgsRasterLayer, QgsRasterShader, QgsSingleBandPseudoColorRenderer
    from qgis.PyQt.QtGui import QColor
    layer = QgsRasterLayer(path, name)
    ds = gdal.Open(path)
    band = ds.GetRasterBand(1)
    z = band.ReadAsArray().astype(float)
    nd = band.GetNoDataValue()
    z = z[np.isfinite(z) & (z != nd)] if nd is not None else z[np.isfinite(z)]
    lo, hi = np.percentile(z, [2, 98])
    colours = ["#2b83ba", "#abdda4", "#ffffbf", "#fdae61", "#a6611a"]
    ramp = QgsColorRampShader(float(lo), float(hi))
    ramp.setColorRampType(QgsColorRampShader.Type.Interpolated)
    ramp.setColorRampItemList([QgsColorRampShader.ColorRampItem(float(v), QColor(c), f"{v:.0f} m")
                               for v, c in zip(np.linspace(lo, hi, len(colours)), colours)])
    shader = QgsRasterShader()
    shader.setRasterShaderFunction(ramp)
    renderer = QgsSingleBandPseudoColorRenderer(layer.dataProvider(), 1, shader)
    renderer.setOpacity(opacity)
    layer.setRenderer(renderer)
    return layer, (float(lo), float(hi))


def points_layer(mission_obj, crs):
    """Memory point layer of the mission's ground points: control red triangles (labelled
    by id), check blue circles; hollow, so the target plate shows inside."""
    from qgis.core import (QgsCategorizedSymbolRenderer, QgsFeature, QgsField, QgsGeometry, QgsMarkerSymbol,
                           QgsPalLayerSettings, QgsPointXY, QgsRendererCategory, QgsTextFormat,
                           QgsVectorLayer, QgsVectorLayerSimpleLabeling)
    from qgis.PyQt.QtCore import QVariant
    from qgis.PyQt.QtGui import QColor, QFont
    gp = mission_obj.ground_points
    layer = QgsVectorLayer("Point", "ground points", "memory")
    layer.setCrs(crs)
    pr = layer.dataProvider()
    pr.addAttributes([QgsField("id", QVariant.String), QgsField("role", QVariant.String)])
    layer.updateFields()
    feats = []
    for pid, (x, y, _), role in zip(gp.ids, gp.xyz, gp.role):
        f = QgsFeature(layer.fields())
        f.setGeometry(QgsGeometry.fromPointXY(QgsPointXY(float(x), float(y))))
        f.setAttributes([str(pid), str(role)])
        feats.append(f)
    pr.addFeatures(feats)
    layer.updateExtents()
    style = {"control": ("triangle", "#e31a1c", "3.4"), "check": ("circle", "#1f78b4", "2.6")}
    cats = [QgsRendererCategory(role, QgsMarkerSymbol.createSimple(
        {"name": n, "color": "0,0,0,0", "size": s, "outline_color": c, "outline_width": "0.5"}), role)
        for role, (n, c, s) in style.items()]
    layer.setRenderer(QgsCategorizedSymbolRenderer("role", cats))
    pal = QgsPalLayerSettings()
    pal.fieldName = "if(\"role\" = 'control', \"id\", '')"
    pal.isExpression = True
    pal.enabled = True
    fmt = QgsTextFormat()
    fmt.setFont(QFont("DejaVu Sans"))
    fmt.setSize(7)
    fmt.setColor(QColor("white"))
    fmt.buffer().setEnabled(True)
    fmt.buffer().setColor(QColor("black"))
    fmt.buffer().setSize(0.6)
    pal.setFormat(fmt)
    layer.setLabeling(QgsVectorLayerSimpleLabeling(pal))
    layer.setLabelsEnabled(True)
    return layer


def outline_layer(items, crs):
    """Memory polygon layer of (name, WKT, colour, width mm, dashed) outlines, unfilled."""
    from qgis.core import (QgsCategorizedSymbolRenderer, QgsFeature, QgsField, QgsFillSymbol, QgsGeometry,
                           QgsRendererCategory, QgsVectorLayer)
    from qgis.PyQt.QtCore import QVariant
    layer = QgsVectorLayer("Polygon", "outlines", "memory")
    layer.setCrs(crs)
    pr = layer.dataProvider()
    pr.addAttributes([QgsField("name", QVariant.String)])
    layer.updateFields()
    cats, feats = [], []
    for name, wkt, colour, width, dashed in items:
        f = QgsFeature(layer.fields())
        f.setGeometry(QgsGeometry.fromWkt(wkt))
        f.setAttributes([name])
        feats.append(f)
        sym = QgsFillSymbol.createSimple({"color": "0,0,0,0", "outline_color": colour, "outline_width": str(width),
                                          "outline_style": "dash" if dashed else "solid"})
        cats.append(QgsRendererCategory(name, sym, name))
    pr.addFeatures(feats)
    layer.updateExtents()
    layer.setRenderer(QgsCategorizedSymbolRenderer("name", cats))
    return layer


# ------------------------------------------------------------------ rendering
def render(layers, crs, extent, size):
    """QImage of ``layers`` (first on top) drawn by QGIS on ``extent`` in ``crs``."""
    from qgis.core import QgsMapRendererCustomPainterJob, QgsMapSettings
    from qgis.PyQt.QtCore import QSize
    from qgis.PyQt.QtGui import QColor, QImage, QPainter
    ms = QgsMapSettings()
    ms.setLayers(layers)
    ms.setDestinationCrs(crs)
    ms.setOutputSize(QSize(*size))
    ms.setExtent(extent)
    ms.setBackgroundColor(QColor("white"))
    ms.setFlag(ms.Flag.Antialiasing, True)
    ms.setFlag(ms.Flag.DrawLabeling, True)
    img = QImage(QSize(*size), QImage.Format.Format_ARGB32_Premultiplied)
    img.fill(QColor("white"))
    painter = QPainter(img)
    job = QgsMapRendererCustomPainterJob(ms, painter)
    job.start()
    job.waitForFinished()
    painter.end()
    return img, ms


def _legend(img, rows, title=None):
    """A legend box (colour swatch + text per row) in the upper left corner."""
    from qgis.PyQt.QtCore import QRectF, Qt
    from qgis.PyQt.QtGui import QColor, QFont, QPainter, QPen
    p = QPainter(img)
    p.setRenderHint(QPainter.RenderHint.Antialiasing)
    font = QFont("DejaVu Sans")
    font.setPixelSize(13)
    p.setFont(font)
    lines = ([(None, title)] if title else []) + list(rows)
    w = 16 + max(p.fontMetrics().horizontalAdvance(t) for _, t in lines) + 24
    h = 10 + 19 * len(lines)
    p.setPen(Qt.PenStyle.NoPen)
    p.setBrush(QColor(255, 255, 255, 220))
    p.drawRect(QRectF(8, 8, w, h))
    y = 14
    for colour, text in lines:
        x = 16
        if colour is not None:
            p.setPen(QPen(QColor(colour), 3))
            p.drawLine(16, y + 8, 30, y + 8)
            x = 38
        p.setPen(QColor("black"))
        p.drawText(QRectF(x, y, w, 18), Qt.AlignmentFlag.AlignVCenter, text)
        y += 19
    p.end()


def _padded(rect, frac=0.04):
    from qgis.core import QgsRectangle
    r = QgsRectangle(rect)
    r.grow(frac * max(r.width(), r.height()))
    return r


def _size_for(extent, width):
    return width, max(100, int(round(width * extent.height() / extent.width())))


# ------------------------------------------------------------------ checks
def extent_check(path):
    """Bounding box of the geotransform corners of ``path`` against QGIS's
    ``QgsRasterLayer.extent()``: {"gdal": (xmin, ymin, xmax, ymax), "qgis": (...),
    "max_diff_m", "pixel_size_m", "max_diff_px", "rotation_deg"}."""
    import numpy as np
    from osgeo import gdal
    from qgis.core import QgsRasterLayer
    c = gt_corners(path)
    gt = gdal.Open(path).GetGeoTransform()
    e = QgsRasterLayer(path, "check").extent()
    g = (c[:, 0].min(), c[:, 1].min(), c[:, 0].max(), c[:, 1].max())
    q = (e.xMinimum(), e.yMinimum(), e.xMaximum(), e.yMaximum())
    d = float(np.max(np.abs(np.subtract(g, q))))
    p = float(np.hypot(gt[1], gt[4]))
    return {"gdal": [float(v) for v in g], "qgis": [float(v) for v in q], "max_diff_m": d, "pixel_size_m": p,
            "max_diff_px": d / p, "rotation_deg": float(np.degrees(np.arctan2(gt[2], gt[5])) % 180.0)}


def identify_check(path, xy, shift_px=(0, 0)):
    """At each mission-CRS point of ``xy`` (n, 2) inside the opaque part of ``path``: the
    value QGIS identifies on the layer against the value GDAL holds at the pixel of the
    inverse geotransform. Returns {"points", "equal", "within_1px"} (counts): ``equal``
    the same value; ``within_1px`` QGIS's value found in GDAL's 3 x 3 neighbourhood
    (QGIS resamples a rotated grid by nearest neighbour onto a north-up one).
    ``shift_px`` (cols, rows) moves GDAL's pixel: a misplaced raster, which must fail."""
    import numpy as np
    from osgeo import gdal
    from qgis.core import QgsPointXY, QgsRaster, QgsRasterLayer
    ds = gdal.Open(path)
    img = ds.GetRasterBand(1).ReadAsArray()
    alpha = ds.GetRasterBand(ds.RasterCount).ReadAsArray()
    inv = gdal.InvGeoTransform(ds.GetGeoTransform())
    layer = QgsRasterLayer(path, "identify")
    prov = layer.dataProvider()
    n = equal = near = 0
    for x, y in np.asarray(xy, float):
        c = int(np.floor(inv[0] + inv[1] * x + inv[2] * y)) + int(shift_px[0])
        r = int(np.floor(inv[3] + inv[4] * x + inv[5] * y)) + int(shift_px[1])
        if not (1 <= r < img.shape[0] - 1 and 1 <= c < img.shape[1] - 1) or not alpha[r - 1:r + 2, c - 1:c + 2].all():
            continue
        res = prov.identify(QgsPointXY(float(x), float(y)), QgsRaster.IdentifyFormat.IdentifyFormatValue)
        v = res.results().get(1)
        if v is None:
            continue
        n += 1
        equal += int(v == img[r, c])
        near += int(np.any(img[r - 1:r + 2, c - 1:c + 2] == v))
    return {"points": n, "equal": equal, "within_1px": near}


def nonblank(path):
    """(distinct colours, share of non-white pixels) of a PNG, through QImage."""
    import numpy as np
    from qgis.PyQt.QtGui import QImage
    img = QImage(path).convertToFormat(QImage.Format.Format_RGB32)
    ptr = img.constBits()
    ptr.setsize(img.sizeInBytes())
    a = np.frombuffer(ptr, np.uint8).reshape(img.height(), img.bytesPerLine() // 4, 4)[:, :img.width(), :3]
    flat = a.reshape(-1, 3)
    return len(np.unique(flat[::7], axis=0)), float(np.mean(np.any(flat < 250, axis=1)))


# ------------------------------------------------------------------ the pictures
def make_screenshots(mission, work, img_dir, products=None, dtm="match", width=1200, progress=None):
    """Write rectify_over_base.png, rectify_rotated_grid.png and ortho_dtm.png into
    ``img_dir`` from the products of ``mission`` (made under ``work`` unless ``products``,
    as from :func:`make_products`, is given). A QgsApplication must be running. Returns
    {"pngs": {name: path}, "extent": {channel: extent_check}, "identify": {...},
    "ortho": {"ncc", "targets", "rms_x_px", "rms_y_px"}}."""
    import numpy as np
    from osgeo import gdal
    from qgis.core import QgsRectangle
    from qgis.PyQt.QtCore import QLineF, QRect
    from qgis.PyQt.QtGui import QColor, QPainter, QPen
    from threeline.core.products.ortho_check import ortho_against_reference

    os.makedirs(img_dir, exist_ok=True)
    os.makedirs(work, exist_ok=True)
    products = products or make_products(mission, work, dtm, progress)
    crs, m = _crs(mission)
    truth = os.path.join(mission, "truth")
    stretch = grey_range(os.path.join(truth, "ortho.tif"))
    base = raster_layer(os.path.join(truth, "ortho.tif"), "truth ortho (base)", stretch=stretch)
    pts = points_layer(m, crs)
    pngs, report = {}, {"extent": {}, "identify": {}}

    # 1. the rectified nadir image over the base, the ground points on top
    nadir = raster_layer(products["nadir"], "rectified nadir", opacity=0.6, stretch=stretch)
    ext = _padded(nadir.extent())
    edge = outline_layer([("nadir", data_outline(products["nadir"]), CHANNEL_COLOURS["nadir"], 0.5, False)], crs)
    img, _ = render([pts, edge, nadir, base], crs, ext, _size_for(ext, width))
    h = float(gdal.Open(products["nadir"]).GetMetadataItem("THREELINE_PLANE_H"))
    _legend(img, [(CHANNEL_COLOURS["nadir"], "edge of the rectified nadir image"),
                  ("#e31a1c", "ground control point"), ("#1f78b4", "check point")],
            title=f"rectified nadir (plane h = {h:.0f} m, 60 %) over the truth ortho")
    pngs["rectify_over_base"] = os.path.join(img_dir, "rectify_over_base.png")
    img.save(pngs["rectify_over_base"])

    # 2. the rotated grid's outline and each channel's data over the base
    corners = gt_corners(products["nadir"])
    ring = ", ".join(f"{x:.3f} {y:.3f}" for x, y in np.vstack([corners, corners[:1]]))
    items = [("grid", f"POLYGON(({ring}))", GRID_COLOUR, 0.9, True)]
    track = float(gdal.Open(products["nadir"]).GetMetadataItem("THREELINE_TRACK_DEG"))
    for ch in CHANNELS:
        wkt = data_outline(products[ch])
        if wkt:
            items.append((ch, wkt, CHANNEL_COLOURS[ch], 0.6, False))
    outlines = outline_layer(items, crs)
    ext = QgsRectangle(outlines.extent())
    ext.combineExtentWith(nadir.extent())
    ext = _padded(ext)
    img, _ = render([pts, outlines, base], crs, ext, _size_for(ext, width))
    _legend(img, [(GRID_COLOUR, f"rotated grid (geotransform corners), track {track:.2f} deg")]
            + [(CHANNEL_COLOURS[ch], f"{ch} data (alpha band)") for ch in CHANNELS])
    pngs["rectify_rotated_grid"] = os.path.join(img_dir, "rectify_rotated_grid.png")
    img.save(pngs["rectify_rotated_grid"])

    # 3. swipe: the ortho left, the DTM (colour ramp over its hillshade) right
    shade = raster_layer(hillshade(products["dtm"], os.path.join(work, "dtm_hillshade.tif")), "hillshade")
    colour, (lo, hi) = dtm_layer(products["dtm"], "DTM", opacity=0.55)
    orth = raster_layer(products["ortho"], "ortho", stretch=stretch)
    ext = QgsRectangle(orth.extent())
    ext.combineExtentWith(colour.extent())
    ext = _padded(ext, 0.02)
    size = _size_for(ext, width)
    under, _ = render([colour, shade], crs, ext, size)
    over, _ = render([orth], crs, ext, size)
    # the swipe line through the middle of the DTM (it covers the triple overlap only)
    dx = colour.extent().center().x() - ext.xMinimum()
    half = int(round(size[0] * dx / ext.width()))
    p = QPainter(under)
    p.drawImage(QRect(0, 0, half, size[1]), over, QRect(0, 0, half, size[1]))
    p.setPen(QPen(QColor("white"), 3))
    p.drawLine(QLineF(half, 0, half, size[1]))
    p.end()
    dtm_name = "threeline:dtm" if dtm == "match" else "truth DEM"
    _legend(under, [(None, "left: ortho (nadir, truth DEM)"),
                    (None, f"right: {dtm_name}, {lo:.0f} .. {hi:.0f} m over its hillshade")])
    pngs["ortho_dtm"] = os.path.join(img_dir, "ortho_dtm.png")
    under.save(pngs["ortho_dtm"])

    # the checks
    gp_xy = m.ground_points.xyz[:, :2]
    for ch in CHANNELS:
        report["extent"][ch] = extent_check(products[ch])
        report["identify"][ch] = identify_check(products[ch], gp_xy)
    ncc, offs = ortho_against_reference(products["ortho"], os.path.join(truth, "ortho.tif"), gp_xy)
    report["ortho"] = {"ncc": ncc, "targets": int(len(offs)),
                       "rms_x_px": float(np.sqrt(np.mean(offs[:, 0] ** 2))) if len(offs) else None,
                       "rms_y_px": float(np.sqrt(np.mean(offs[:, 1] ** 2))) if len(offs) else None}
    if dtm == "match":
        from threeline.core.products.dtm_check import dtm_against_reference
        r = dtm_against_reference(products["dtm"], os.path.join(truth, "dem.tif"), os.path.join(truth, "ortho.tif"))
        report["dtm"] = {"coverage": r["coverage"], "all": r["all"], "open": r["open"], "steep": r["steep"]}
    report["pngs"] = {k: {"path": v, "colours_non_white": nonblank(v)} for k, v in pngs.items()}
    return report


def print_report(report):
    for ch, e in report["extent"].items():
        i = report["identify"][ch]
        print(f"screens: {ch:8s} rotated {e['rotation_deg']:7.3f} deg, geotransform corners vs "
              f"QgsRasterLayer.extent(): max {e['max_diff_m']:.3f} m = {e['max_diff_px']:.2f} px; "
              f"identify at {i['points']} ground points: {i['equal']} same pixel, {i['within_1px']} within 1 px")
    o = report["ortho"]
    if o["targets"]:
        print(f"screens: ortho NCC with truth {o['ncc']:.3f}, {o['targets']} targets RMS x/y "
              f"{o['rms_x_px']:.2f}/{o['rms_y_px']:.2f} px")
    if "dtm" in report:
        d = report["dtm"]
        print(f"screens: DTM coverage of the triple overlap {100 * d['coverage']:.1f} %, error against the "
              "truth DEM: " + ", ".join(f"{k} RMSE {d[k]['rmse_m']:.2f} m (n={d[k]['n']})"
                                        for k in ("all", "open", "steep") if d[k]["n"]))
    for name, v in report["pngs"].items():
        n, share = v["colours_non_white"]
        print(f"screens: {v['path']}: {n} colours, {100 * share:.0f} % non-white")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", default=os.path.join(REPO, "build", "screens"))
    ap.add_argument("--img", default=os.path.join(REPO, "docs", "img"))
    ap.add_argument("--mission", help="an existing simulated mission (default: simulate mini into WORK/mission)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--dtm", choices=("match", "truth"), default="match")
    ap.add_argument("--width", type=int, default=1200)
    ap.add_argument("--reuse", action="store_true", help="draw the products already under WORK (no processing)")
    a = ap.parse_args(argv)
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    import_threeline()
    from qgis.core import QgsApplication
    app = QgsApplication([], False)
    app.initQgis()
    try:
        mission = a.mission
        if not mission and a.reuse:
            mission = os.path.join(a.work, "mission")
        elif not mission:
            from threeline.core.simulation.simulate import simulate_mission
            mission = os.path.join(a.work, "mission")
            simulate_mission("mini", a.seed, mission, overwrite=True)
        mission = os.path.abspath(mission)
        products = product_paths(mission, a.work, a.dtm) if a.reuse else None
        report = make_screenshots(mission, a.work, a.img, products, dtm=a.dtm, width=a.width)
        print_report(report)
        with open(os.path.join(a.work, "screens.json"), "w", encoding="utf-8") as f:
            json.dump(report, f, indent=2)
    finally:
        app.exitQgis()


if __name__ == "__main__":
    main()
