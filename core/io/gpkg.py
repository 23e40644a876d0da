"""The one GeoPackage writer: a single vector layer from columns, written atomically.

Used for the tie-point layer (core/matching/output.py) and residuals.gpkg
(core/adjustment/outputs.py). Field values that are None or not finite are left null;
the file is written under a temporary name beside ``path`` and renamed (a failure or a
cancel leaves no half-written GeoPackage).
"""
from __future__ import annotations

import os

import numpy as np
from osgeo import ogr

from .atomic import atomic_path
from .layer_styles import add_layer_style

ogr.UseExceptions()

FIELD_TYPES = {"str": ogr.OFTString, "int": ogr.OFTInteger, "real": ogr.OFTReal}


def _value(kind, v):
    if v is None:
        return None
    if kind == "str":
        return str(v)
    if not np.isfinite(v):
        return None
    return int(v) if kind == "int" else float(v)


def write_layer(path, layer, srs, geometry_type, coordinates, fields=(), style=None):
    """Write ``path`` (GeoPackage) with one layer ``layer``.

    ``srs``: an osr.SpatialReference or None; ``geometry_type``: an ogr wkb type
    (``ogr.wkbPoint``, ``ogr.wkbLineString25D``, ...); ``coordinates``: (N, vertices,
    2 or 3) array, one feature per row (2D vertices via AddPoint_2D); ``fields``: a
    sequence of (name, kind, values) with kind "str" | "int" | "real" and N values;
    ``style``: optional (name, QML text), stored as the layer's default style in the
    ``layer_styles`` table (:mod:`.layer_styles`). Returns ``path``.
    """
    coordinates = np.asarray(coordinates, float)
    n = coordinates.shape[0]
    fields = [(name, kind, list(values)) for name, kind, values in fields]
    for name, _, values in fields:
        if len(values) != n:
            raise ValueError(f"field {name}: {len(values)} values for {n} features")
    with atomic_path(path) as tmp:
        os.remove(tmp)                  # the driver creates the file itself
        ds = ogr.GetDriverByName("GPKG").CreateDataSource(tmp)
        lyr = ds.CreateLayer(layer, srs, geometry_type)
        for name, kind, _ in fields:
            lyr.CreateField(ogr.FieldDefn(name, FIELD_TYPES[kind]))
        defn = lyr.GetLayerDefn()
        ds.StartTransaction()
        for i in range(n):
            f = ogr.Feature(defn)
            for k, (_, kind, values) in enumerate(fields):
                v = _value(kind, values[i])
                if v is not None:
                    f.SetField(k, v)        # by index: the name lookup per value costs more than the write
            g = ogr.Geometry(geometry_type)
            for vertex in coordinates[i]:
                if vertex.size == 2:
                    g.AddPoint_2D(float(vertex[0]), float(vertex[1]))
                else:
                    g.AddPoint(float(vertex[0]), float(vertex[1]), float(vertex[2]))
            f.SetGeometry(g)
            lyr.CreateFeature(f)
        ds.CommitTransaction()
        if style is not None:
            add_layer_style(ds, layer, *style)
        ds = None
    return path
