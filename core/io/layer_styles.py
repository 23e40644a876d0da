"""Default layer styles of the products: the QML files of the plugin's ``styles/`` folder
(written by scripts/build_styles.py from the QGIS symbology API) and their copy in a
GeoPackage's ``layer_styles`` table, the table QGIS reads a layer's default style from
(the schema QGIS's OGR provider creates: one row per style, ``useAsDefault`` 1).

A QML may hold ``@NAME@`` placeholders (e.g. ``@ARROW_SCALE@`` in the residual arrows'
legend) filled with the layer's values when it is written (:func:`style_qml`).
"""
from __future__ import annotations

import datetime
import os

from osgeo import ogr

from ..errors import OutputError

ogr.UseExceptions()

# the plugin root's styles/ (shipped in the zip beside data/)
STYLES_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "styles")

LAYER_STYLES_FIELDS = (("f_table_catalog", ogr.OFTString), ("f_table_schema", ogr.OFTString),
                       ("f_table_name", ogr.OFTString), ("f_geometry_column", ogr.OFTString),
                       ("styleName", ogr.OFTString), ("styleQML", ogr.OFTString), ("styleSLD", ogr.OFTString),
                       ("useAsDefault", ogr.OFTInteger), ("description", ogr.OFTString), ("owner", ogr.OFTString),
                       ("ui", ogr.OFTString), ("update_time", ogr.OFTDateTime))


def style_path(name) -> str:
    """``styles/<name>.qml`` of the plugin."""
    return os.path.join(STYLES_DIR, f"{name}.qml")


def style_qml(name, **values) -> str:
    """The QML text of style ``name`` with every ``@KEY@`` replaced by ``values[key]``."""
    path = style_path(name)
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as exc:
        raise OutputError(f"{path}: the plugin's style {name!r} cannot be read ({exc})") from None
    for key, value in values.items():
        text = text.replace(f"@{key.upper()}@", str(value))
    return text


def add_layer_style(ds, layer, name, qml, description=""):
    """Store ``qml`` as the default style of ``layer`` in the open GeoPackage ``ds``
    (an ogr DataSource), creating the ``layer_styles`` table when it is absent."""
    styles = ds.GetLayerByName("layer_styles")
    if styles is None:
        styles = ds.CreateLayer("layer_styles", None, ogr.wkbNone)
        for field, kind in LAYER_STYLES_FIELDS:
            defn = ogr.FieldDefn(field, kind)
            if field == "useAsDefault":
                defn.SetSubType(ogr.OFSTBoolean)
            styles.CreateField(defn)
    lyr = ds.GetLayerByName(layer)
    f = ogr.Feature(styles.GetLayerDefn())
    values = {"f_table_catalog": "", "f_table_schema": "", "f_table_name": layer,
              "f_geometry_column": lyr.GetGeometryColumn() if lyr is not None else "", "styleName": name,
              "styleQML": qml, "styleSLD": "", "useAsDefault": 1, "description": description, "owner": "",
              "ui": ""}
    for key, value in values.items():
        f.SetField(key, value)
    now = datetime.datetime.now(datetime.timezone.utc)
    f.SetField("update_time", now.year, now.month, now.day, now.hour, now.minute, now.second, 100)
    styles.CreateFeature(f)
