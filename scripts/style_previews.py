"""PNG of the default style of the adjustment's residual layer (issue 14), rendered
offscreen from a real run: the sample mission (core/io/sample_mission.py) adjusted by
the aerotriangulate workflow, residuals.gpkg (its style from the GeoPackage's
layer_styles) and points.csv (delimited text, styles/ground_points.qml) drawn with their
legend into ``docs/img/style_residuals.png``:

    QT_QPA_PLATFORM=offscreen .venv/bin/python scripts/style_previews.py [--out docs/img]
"""
import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from threeline_path import REPO, import_threeline  # noqa: E402


def render(layers, path, width=1400, height=760, legend_width=560):
    from qgis.core import (QgsLayerTree, QgsLayerTreeModel, QgsLegendRenderer, QgsLegendSettings,
                           QgsMapRendererCustomPainterJob, QgsMapSettings, QgsRenderContext)
    from qgis.PyQt.QtCore import QSize
    from qgis.PyQt.QtGui import QColor, QImage, QPainter
    image = QImage(width, height, QImage.Format.Format_ARGB32)
    image.fill(QColor(255, 255, 255))
    settings = QgsMapSettings()
    settings.setLayers(layers)
    settings.setDestinationCrs(layers[0].crs())
    extent = layers[0].extent()
    for lyr in layers[1:]:
        extent.combineExtentWith(lyr.extent())
    settings.setExtent(extent.buffered(0.05 * max(extent.width(), extent.height())))
    settings.setOutputSize(QSize(width - legend_width, height))
    settings.setBackgroundColor(QColor(255, 255, 255))
    painter = QPainter(image)
    painter.setRenderHint(QPainter.RenderHint.Antialiasing)
    job = QgsMapRendererCustomPainterJob(settings, painter)
    job.start()
    job.waitForFinished()
    root = QgsLayerTree()
    for lyr in layers:
        root.addLayer(lyr)
    model = QgsLayerTreeModel(root)          # kept alive while the legend draws
    legend = QgsLegendRenderer(model, QgsLegendSettings())
    painter.translate(width - legend_width + 10, 10)
    painter.scale(2.4, 2.4)                  # a legend readable beside the map
    context = QgsRenderContext.fromQPainter(painter)
    legend.drawLegend(context)
    painter.end()
    if not image.save(path):
        raise SystemExit(f"{path}: not written")
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join(REPO, "docs", "img"))
    args = parser.parse_args(argv)
    from qgis.core import QgsApplication, QgsVectorLayer
    app = QgsApplication([], False)
    app.initQgis()
    import_threeline()
    from threeline.core.io.sample_mission import write_sample_mission
    from threeline.core.workflows.aerotriangulate import aerotriangulate
    from threeline.processing.layer_outputs import apply_style, csv_points_uri
    with tempfile.TemporaryDirectory() as tmp:
        mission = write_sample_mission(os.path.join(tmp, "mission"))
        result, paths = aerotriangulate(mission, os.path.join(tmp, "at"))
        res = QgsVectorLayer(paths["residuals"] + "|layername=residuals", "Image residuals", "ogr")
        provider, uri = csv_points_uri(paths["points"], result.problem.crs.crs_text).split("://", 1)
        pts = QgsVectorLayer(uri, "Adjusted points", provider)
        assert apply_style(res, "residuals") and apply_style(pts, "ground_points")
        os.makedirs(args.out, exist_ok=True)
        print(render([res, pts], os.path.join(args.out, "style_residuals.png")))     # arrows above the points
        res = pts = None
    app.exitQgis()


if __name__ == "__main__":
    main()
