"""The products arrive in QGIS as a user expects (issue 14): run in the desktop's way
(``processing.runAndLoadResults``: layers loaded on completion, post-processors applied)
on an offscreen QgsApplication, the products are valid layers of the project with their
CRS and the plugin's styles; every CSV the plugin writes opens in QGIS's delimited-text
provider with its defaults."""
import csv
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "core"))

pytestmark = pytest.mark.qgis


@pytest.fixture()
def empty_project(qgis_processing):
    from qgis.core import QgsProject
    QgsProject.instance().clear()
    yield QgsProject.instance()
    QgsProject.instance().clear()


def _csv_layer(path, crs, x="x", y="y"):
    from qgis.core import QgsVectorLayer

    from threeline.processing.layer_outputs import csv_points_uri
    uri = csv_points_uri(path, crs, x, y).split("://", 1)[1]
    return QgsVectorLayer(uri, "t", "delimitedtext")


def _rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_aerotriangulate_products_load_styled(threeline_provider, empty_project, good_mission, tmp_path):
    import processing
    from qgis.core import QgsCoordinateReferenceSystem, QgsWkbTypes

    from threeline.core.io.mission_io import load_mission
    out = tmp_path / "at"
    results = processing.runAndLoadResults("threeline:aerotriangulate",
                                           {"MISSION": str(good_mission), "OUTPUT_FOLDER": str(out)})
    crs = QgsCoordinateReferenceSystem(load_mission(str(good_mission)).crs)
    assert results["REPORT"] == str(out / "report.html")
    layers = list(empty_project.mapLayers().values())
    residuals = [lyr for lyr in layers if "residuals.gpkg" in lyr.source()]
    points = [lyr for lyr in layers if "points.csv" in lyr.source()]
    assert len(residuals) == 1 and len(points) == 1, [lyr.source() for lyr in layers]
    res, pts = residuals[0], points[0]
    assert res.isValid() and res.geometryType() == QgsWkbTypes.LineGeometry and res.crs() == crs
    assert res.featureCount() > 0
    # the style of the GeoPackage: rule-based arrows, the exaggeration in the legend and the layer name
    assert res.renderer().type() == "RuleRenderer"
    top = res.renderer().rootRule().children()[0]
    scale = next(iter(res.getFeatures()))["arrow_scale_m_per_px"]
    assert "1 px = {:.3g} m".format(scale) in top.label() and "{:.3g} m".format(scale) in res.name()
    assert any(r.filterExpression() == "\"status\" = 'rejected'" for r in top.children())
    symbol_layer = top.children()[0].symbol().symbolLayer(0)
    assert symbol_layer.layerType() == "ArrowLine"
    # points.csv: a delimited-text point layer in the mission CRS, one feature per row, styled by role
    assert pts.providerType() == "delimitedtext" and pts.isValid() and pts.crs() == crs
    rows = _rows(out / "points.csv")
    assert pts.featureCount() == len(rows) > 0
    assert pts.renderer().type() == "categorizedSymbol" and pts.renderer().classAttribute() == "role"
    first = next(iter(pts.getFeatures()))
    row = next(r for r in rows if r["id"] == first["id"])
    assert first.geometry().asPoint().x() == pytest.approx(float(row["x"]))


def test_gpkg_default_style_loads_outside_processing(qgis_processing, good_mission, tmp_path):
    """Dropped from the browser (no post-processor): QGIS takes the GeoPackage's own style."""
    import processing
    from qgis.core import QgsVectorLayer
    out = tmp_path / "at"
    processing.run("threeline:aerotriangulate", {"MISSION": str(good_mission), "OUTPUT_FOLDER": str(out)})
    layer = QgsVectorLayer(str(out / "residuals.gpkg") + "|layername=residuals", "r", "ogr")
    assert layer.isValid() and layer.renderer().type() == "RuleRenderer"


@pytest.fixture(scope="module")
def short_mission(tmp_path_factory):
    from sim_fixtures import make_mission
    return make_mission(tmp_path_factory, "rectify_short", n_lines=800, n_points=30)


def test_written_csvs_open_as_delimited_text(threeline_provider, short_mission, tmp_path):
    """ground_points.csv, measurements.csv (simulator), trajectory.csv (mechanize) with
    the provider's defaults: header in the first line, the right geometry and CRS."""
    import processing
    from qgis.core import QgsCoordinateReferenceSystem, QgsVectorLayer, QgsWkbTypes
    folder, _ = short_mission
    from threeline.core.io.mission_io import load_mission
    mission = load_mission(str(folder / "mission.json"))
    crs = mission.crs
    gp = _csv_layer(folder / "ground_points.csv", crs)
    assert gp.isValid() and gp.geometryType() == QgsWkbTypes.PointGeometry
    assert gp.crs() == QgsCoordinateReferenceSystem(crs)
    assert gp.featureCount() == len(_rows(folder / "ground_points.csv"))
    m = QgsVectorLayer(QgsCsvUri(folder / "measurements.csv"), "m", "delimitedtext")
    assert m.isValid() and m.featureCount() == len(_rows(folder / "measurements.csv"))
    assert m.fields().indexOf("line") >= 0 and m.fields().field("line").isNumeric()
    out = tmp_path / "mech"
    results = processing.run("threeline:mechanize", {"MISSION": str(folder), "OUTPUT_FOLDER": str(out)})
    assert results["TRAJECTORY_LAYERS"]
    for uri in results["TRAJECTORY_LAYERS"]:
        provider, source = uri.split("://", 1)
        layer = QgsVectorLayer(source, "t", provider)
        assert layer.isValid() and layer.geometryType() == QgsWkbTypes.PointGeometry
        assert layer.crs().authid() == "EPSG:4326"
        path = source.split("?")[0].replace("file://", "")
        assert layer.featureCount() == len(_rows(path)) > 0
        assert layer.fields().field("time").isNumeric()


def QgsCsvUri(path):  # noqa: N802
    """A delimited-text URI without geometry, the provider's defaults otherwise."""
    from qgis.PyQt.QtCore import QUrl
    return QUrl.fromLocalFile(str(path)).toString() + "?type=csv&detectTypes=yes&geomType=none"
