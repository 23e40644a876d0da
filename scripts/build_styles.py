"""Write the default layer styles ``styles/*.qml`` of the ThreeLine products from the
QGIS symbology API (run after changing a renderer; the QML files are committed and
shipped in the plugin zip):

    QT_QPA_PLATFORM=offscreen .venv/bin/python scripts/build_styles.py

- ``residuals``: residuals.gpkg of threeline:aerotriangulate, one arrow per image
  observation coloured by its normalized residual max(|w_line|, |w_sample|), rejected
  observations red and dashed; the root rule's legend label carries ``@ARROW_SCALE@``,
  replaced by the layer's exaggeration (ground metres per pixel of residual) when the
  style is written into the GeoPackage (core/io/layer_styles.py).
- ``ground_points``: points by ``role`` (control, check, tie).
- ``tie_points``: tie points of threeline:tiepoints by their number of rays.
- ``dtm`` (colour ramp) and ``dtm_hillshade`` (drawn above it, multiply): a DTM.
- ``ortho``: a single-channel ortho/rectified image, grey with its alpha band 2.
"""
import os
import sys
import tempfile

import numpy as np
from osgeo import gdal
from qgis.core import (
    QgsApplication,
    QgsArrowSymbolLayer,
    QgsCategorizedSymbolRenderer,
    QgsColorRampShader,
    QgsContrastEnhancement,
    QgsFillSymbol,
    QgsGradientColorRamp,
    QgsGradientStop,
    QgsHillshadeRenderer,
    QgsLineSymbol,
    QgsMarkerSymbol,
    QgsRasterLayer,
    QgsRasterShader,
    QgsRendererCategory,
    QgsRuleBasedRenderer,
    QgsSingleBandGrayRenderer,
    QgsSingleBandPseudoColorRenderer,
    QgsVectorLayer,
)
from qgis.PyQt.QtGui import QColor, QPainter

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STYLES = os.path.join(ROOT, "styles")
W = 'max(abs("w_line"), abs("w_sample"))'


def arrow(colour, dashed=False):
    layer = QgsArrowSymbolLayer()
    layer.setIsCurved(False)
    layer.setIsRepeated(False)
    layer.setArrowWidth(0.35)
    layer.setArrowStartWidth(0.35)
    layer.setHeadLength(1.8)
    layer.setHeadThickness(1.1)
    layer.setSubSymbol(QgsFillSymbol.createSimple({"color": colour, "outline_style": "solid" if dashed else "no",
                                                   "outline_color": "0,0,0,255", "outline_width": "0.1"}))
    sym = QgsLineSymbol()
    sym.changeSymbolLayer(0, layer)     # the symbol takes the layer over
    if dashed:
        sym.setOpacity(0.9)
    return sym


def residuals():
    layer = QgsVectorLayer("LineString?field=status:string&field=w_line:double&field=w_sample:double",
                           "residuals", "memory")
    root = QgsRuleBasedRenderer.Rule(None)
    top = QgsRuleBasedRenderer.Rule(None, label="residual arrows: 1 px = @ARROW_SCALE@ m on the ground")
    root.appendChild(top)
    rules = [
        ("\"status\" = 'rejected'", "rejected (blunder)", "215,25,28,255", True),
        (f"\"status\" <> 'rejected' and {W} < 1", "|w| < 1", "26,150,65,255", False),
        (f"\"status\" <> 'rejected' and {W} >= 1 and {W} < 2", "1 <= |w| < 2", "166,217,106,255", False),
        (f"\"status\" <> 'rejected' and {W} >= 2 and {W} < 3.29", "2 <= |w| < 3.29", "253,174,97,255", False),
        (f"\"status\" <> 'rejected' and {W} >= 3.29", "|w| >= 3.29 (kept)", "202,0,202,255", False),
    ]
    for expr, label, colour, dashed in rules:
        top.appendChild(QgsRuleBasedRenderer.Rule(arrow(colour, dashed), filterExp=expr, label=label))
    top.appendChild(QgsRuleBasedRenderer.Rule(arrow("150,150,150,255"), filterExp="ELSE",
                                              label="no w-test (not redundant)"))
    layer.setRenderer(QgsRuleBasedRenderer(root))
    return layer


def ground_points():
    layer = QgsVectorLayer("Point?field=role:string", "points", "memory")
    cats = [("control", "control point", "triangle", "215,25,28,255", "3.2"),
            ("check", "check point", "square", "43,131,186,255", "2.6"),
            ("tie", "tie point", "circle", "120,120,120,255", "1.6")]
    out = [QgsRendererCategory(v, QgsMarkerSymbol.createSimple({"name": shape, "color": c, "size": size,
                                                                 "outline_color": "0,0,0,255"}), label)
           for v, label, shape, c, size in cats]
    layer.setRenderer(QgsCategorizedSymbolRenderer("role", out))
    return layer


def tie_points():
    layer = QgsVectorLayer("Point?field=rays:integer", "tie_points", "memory")
    root = QgsRuleBasedRenderer.Rule(None)
    for expr, label, c in (('"rays" <= 2', "2 rays", "253,174,97,255"), ('"rays" = 3', "3 rays", "166,217,106,255"),
                           ('"rays" > 3', "4 or more rays", "26,150,65,255")):
        sym = QgsMarkerSymbol.createSimple({"name": "circle", "color": c, "size": "1.6", "outline_style": "no"})
        root.appendChild(QgsRuleBasedRenderer.Rule(sym, filterExp=expr, label=label))
    layer.setRenderer(QgsRuleBasedRenderer(root))
    return layer


def raster(folder, bands=1):
    path = os.path.join(folder, f"r{bands}.tif")
    ds = gdal.GetDriverByName("GTiff").Create(path, 8, 8, bands, gdal.GDT_Float32)
    ds.SetGeoTransform((0, 1, 0, 8, 0, -1))
    for b in range(bands):
        ds.GetRasterBand(b + 1).WriteArray(np.arange(64, dtype=np.float32).reshape(8, 8))
    ds = None
    return QgsRasterLayer(path, "r")


def dtm(folder):
    layer = raster(folder)
    ramp = QgsGradientColorRamp(QColor(43, 131, 186), QColor(215, 25, 28), False,
                                [QgsGradientStop(0.25, QColor(171, 221, 164)),
                                 QgsGradientStop(0.5, QColor(255, 255, 191)),
                                 QgsGradientStop(0.75, QColor(253, 174, 97))])
    fn = QgsColorRampShader(0.0, 63.0, ramp, QgsColorRampShader.Interpolated)
    fn.classifyColorRamp(5, -1)
    shader = QgsRasterShader()
    shader.setRasterShaderFunction(fn)
    layer.setRenderer(QgsSingleBandPseudoColorRenderer(layer.dataProvider(), 1, shader))
    return layer


def dtm_hillshade(folder):
    layer = raster(folder)
    r = QgsHillshadeRenderer(layer.dataProvider(), 1, 315.0, 45.0)
    r.setZFactor(1.0)
    layer.setRenderer(r)
    layer.setBlendMode(QPainter.CompositionMode.CompositionMode_Multiply)
    return layer


def ortho(folder):
    layer = raster(folder, bands=2)
    r = QgsSingleBandGrayRenderer(layer.dataProvider(), 1)
    ce = QgsContrastEnhancement(layer.dataProvider().dataType(1))
    ce.setContrastEnhancementAlgorithm(QgsContrastEnhancement.ContrastEnhancementAlgorithm.StretchToMinimumMaximum)
    ce.setMinimumValue(0.0)
    ce.setMaximumValue(255.0)
    r.setContrastEnhancement(ce)
    r.setAlphaBand(2)
    layer.setRenderer(r)
    return layer


def main():
    app = QgsApplication([], False)
    app.initQgis()
    os.makedirs(STYLES, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        layers = {"residuals": residuals(), "ground_points": ground_points(), "tie_points": tie_points(),
                  "dtm": dtm(tmp), "dtm_hillshade": dtm_hillshade(tmp), "ortho": ortho(tmp)}
        for name, layer in layers.items():
            path = os.path.join(STYLES, name + ".qml")
            msg, ok = layer.saveNamedStyle(path)
            if not ok:
                sys.exit(f"{path}: {msg}")
            print(path)
        layers = None
    app.exitQgis()


if __name__ == "__main__":
    main()
