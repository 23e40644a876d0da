"""The mission's rasters in its layer group: rectified images, ortho images and DTMs
written by threeline:rectify / ortho / mosaic / dtm (docs/formats.md "Rasters written
by the plugin"). A GeoTIFF is the mission's when its ``THREELINE_PRODUCT`` is one of
those and every strip of its ``THREELINE_STRIP`` is a strip of the open mission (a DTM
may name none). Found in a results folder the operator opens, or caught when the
plugin's algorithms load their output into the project. Styles: grey with a 2-98 %
cumulative stretch for images, a terrain colour ramp over the height range for DTMs.
No math here."""

import os

from osgeo import gdal
from qgis.core import (QgsColorRampShader, QgsContrastEnhancement, QgsGradientColorRamp, QgsRasterBandStats,
                       QgsRasterLayer, QgsRasterShader, QgsSingleBandGrayRenderer,
                       QgsSingleBandPseudoColorRenderer)
from qgis.PyQt.QtCore import QCoreApplication

PRODUCTS = ("rectified", "ortho", "dtm")
RASTER_SUFFIXES = (".tif", ".tiff")


def tr(text):
    return QCoreApplication.translate("ThreeLine", text)


def product_metadata(path):
    """The THREELINE_* metadata of a plugin raster, or None (not a GeoTIFF of ours)."""
    if not os.fspath(path).lower().endswith(RASTER_SUFFIXES) or not os.path.isfile(path):
        return None
    try:
        ds = gdal.OpenEx(os.fspath(path), gdal.OF_RASTER)
    except RuntimeError:
        return None
    if ds is None:
        return None
    md = {k: v for k, v in (ds.GetMetadata() or {}).items() if k.startswith("THREELINE_")}
    return md if md.get("THREELINE_PRODUCT") in PRODUCTS else None


def belongs_to(md, session):
    """True when the raster's strips are strips of the session's mission."""
    strips = [s for s in md.get("THREELINE_STRIP", "").split(",") if s]
    if not strips:
        return md.get("THREELINE_PRODUCT") == "dtm"
    return set(strips) <= set(session.strip_names)


def find_products(folder, session):
    """[(path, metadata)] of the mission's rasters under ``folder``, sorted by path."""
    out = []
    for root, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if not d.endswith((".partial", ".tmp")) and not d.startswith("."))
        for f in sorted(files):
            p = os.path.join(root, f)
            md = product_metadata(p)
            if md is not None and belongs_to(md, session):
                out.append((os.path.abspath(p), md))
    return out


def layer_name(path, md):
    kind = md["THREELINE_PRODUCT"]
    parts = [{"rectified": tr("Rectified"), "ortho": tr("Ortho"), "dtm": tr("DTM")}[kind]]
    parts += [md[k] for k in ("THREELINE_STRIP", "THREELINE_CHANNEL") if md.get(k)]
    return " ".join(parts) + " ({0})".format(os.path.basename(path))


def style_raster(layer, md):
    """Grey 2-98 % stretch (rectified, ortho) or a terrain colour ramp (dtm)."""
    provider = layer.dataProvider()
    if md["THREELINE_PRODUCT"] == "dtm":
        stats = provider.bandStatistics(1, QgsRasterBandStats.Stats.Min | QgsRasterBandStats.Stats.Max)
        lo, hi = float(stats.minimumValue), float(stats.maximumValue)
        ramp = QgsGradientColorRamp.create({"color1": "43,131,186,255", "color2": "215,25,28,255",
                                            "stops": "0.33;171,221,164,255:0.66;253,174,97,255"})
        fn = QgsColorRampShader(lo, hi, ramp)
        fn.classifyColorRamp(5, 1, layer.extent(), provider)
        shader = QgsRasterShader(lo, hi)
        shader.setRasterShaderFunction(fn)
        renderer = QgsSingleBandPseudoColorRenderer(provider, 1, shader)
        renderer.setClassificationMin(lo)
        renderer.setClassificationMax(hi)
    else:
        renderer = QgsSingleBandGrayRenderer(provider, 1)
        ce = QgsContrastEnhancement(provider.dataType(1))
        lo, hi = provider.cumulativeCut(1, 0.02, 0.98)
        ce.setContrastEnhancementAlgorithm(QgsContrastEnhancement.ContrastEnhancementAlgorithm.StretchToMinimumMaximum)
        ce.setMinimumValue(lo)
        ce.setMaximumValue(hi)
        renderer.setContrastEnhancement(ce)
    alpha = alpha_band(layer.source())
    if alpha:
        renderer.setAlphaBand(alpha)        # the products' alpha band: transparent outside the strip
    layer.setRenderer(renderer)
    layer.triggerRepaint()
    return layer


def alpha_band(path):
    """1-based number of the raster's alpha band, or 0."""
    try:
        ds = gdal.OpenEx(os.fspath(path).split("|")[0], gdal.OF_RASTER)
    except RuntimeError:
        return 0
    if ds is None:
        return 0
    for i in range(1, ds.RasterCount + 1):
        if ds.GetRasterBand(i).GetColorInterpretation() == gdal.GCI_AlphaBand:
            return i
    return 0


def raster_layer(path, md):
    """A styled QgsRasterLayer of one of the mission's rasters (invalid when GDAL
    cannot read it)."""
    layer = QgsRasterLayer(os.fspath(path), layer_name(path, md), "gdal")
    if layer.isValid():
        style_raster(layer, md)
    return layer
