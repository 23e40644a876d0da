"""One channel of a strip in a `QgsMapCanvas`: the original strip in pixel geometry
(L0, no CRS: map x = sample + 0.5, map y = -(line + 0.5) as QGIS shows a raster without
georeferencing, read off the layer's extent) or its rectified image (L1, mission CRS,
through `core.measurement.transfer.RectifiedLink`). Markers for the cursor link, the
prediction, the measurement and a pending click; a map tool that reports moves, clicks
and keys to the dock."""

from qgis.core import (QgsContrastEnhancement, QgsCoordinateReferenceSystem, QgsPointXY, QgsRasterLayer,
                       QgsRectangle)
from qgis.gui import QgsMapCanvas, QgsMapTool, QgsVertexMarker
from qgis.PyQt.QtCore import Qt
from qgis.PyQt.QtGui import QColor
from qgis.PyQt.QtWidgets import QLabel, QVBoxLayout, QWidget

MARKERS = {  # kind: (icon, colour, size, pen width)
    "linked": (QgsVertexMarker.IconType.ICON_CROSS, "#00e5ff", 14, 1),
    "predicted": (QgsVertexMarker.IconType.ICON_CIRCLE, "#ffd400", 16, 2),
    "measured": (QgsVertexMarker.IconType.ICON_BOX, "#00ff3c", 12, 2),
    "pending": (QgsVertexMarker.IconType.ICON_X, "#ff2d2d", 14, 2),
}


def raster_layer(path, name):
    """A raster layer that never asks for a CRS (strip rasters have none)."""
    options = QgsRasterLayer.LayerOptions()
    options.skipCrsValidation = True
    return QgsRasterLayer(str(path), name, "gdal", options)


def guarded(method):
    """Run a Qt event handler; an exception goes to the message log (an exception
    escaping a Qt virtual would abort QGIS)."""
    import functools
    import traceback

    @functools.wraps(method)
    def wrapper(*args, **kwargs):
        try:
            return method(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001
            from qgis.core import Qgis, QgsMessageLog
            QgsMessageLog.logMessage("{}: {}\n{}".format(type(exc).__name__, exc, traceback.format_exc()),
                                     "ThreeLine", Qgis.MessageLevel.Critical)
            return None
    return wrapper


class PixelTool(QgsMapTool):
    """Reports cursor moves, left clicks and keys of a view to the dock."""

    def __init__(self, view):
        super().__init__(view.canvas)
        self.view = view

    @guarded
    def canvasMoveEvent(self, e):  # noqa: N802
        self.view.dock.on_move(self.view, e.mapPoint())

    @guarded
    def canvasReleaseEvent(self, e):  # noqa: N802
        if e.button() == Qt.MouseButton.LeftButton:
            self.view.dock.on_click(self.view, e.mapPoint())

    @guarded
    def keyPressEvent(self, e):  # noqa: N802
        if self.view.dock.on_key(self.view, e):
            e.accept()
        else:
            e.ignore()


class StripView(QWidget):
    """``channel`` of the dock's current strip."""

    def __init__(self, dock, channel, parent=None):
        super().__init__(parent)
        self.dock = dock
        self.channel = channel
        self.title = QLabel(channel, self)
        self.title.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.canvas = QgsMapCanvas(self)
        self.canvas.setObjectName("ThreeLineView_" + channel)
        self.canvas.setCanvasColor(QColor("#101010"))
        self.canvas.setDestinationCrs(QgsCoordinateReferenceSystem())
        self.canvas.setMinimumSize(160, 160)
        self.canvas.enableAntiAliasing(False)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.title)
        lay.addWidget(self.canvas, 1)
        self.tool = PixelTool(self)
        self.canvas.setMapTool(self.tool)
        self.layer = None
        self.rectified = None          # RectifiedLink in L1 mode
        self.size = None               # (rows, cols) of the raster
        self.markers = {}
        # markers follow every change of the map transform (resizes move the extent)
        self.canvas.extentsChanged.connect(self._update_markers)
        self.canvas.mapCanvasRefreshed.connect(self._update_markers)

    def _update_markers(self):
        for m in self.markers.values():
            m.updatePosition()

    # layer and coordinates --------------------------------------------------------
    def set_layer(self, path, rectified=None):
        """Show the raster ``path``: the original strip, or with ``rectified`` (a
        RectifiedLink) its rectified image."""
        self.clear_markers()
        layer = raster_layer(path, self.channel)
        if not layer.isValid():
            raise ValueError(f"{path}: QGIS cannot open the raster")
        old = self.layer
        self.layer = layer
        self.rectified = rectified
        self.size = (layer.height(), layer.width())
        self.canvas.setDestinationCrs(layer.crs() if rectified is not None else QgsCoordinateReferenceSystem())
        self.canvas.setLayers([layer])
        self.canvas.setExtent(layer.extent())
        self.title.setText(self.channel + (" (L1)" if rectified is not None else ""))
        if old is not None:
            old.deleteLater()

    def pixel_to_map(self, line, sample):
        """Map point of the strip pixel (line, sample) (pixel centres at integers)."""
        if self.rectified is not None:
            xy = self.rectified.from_strip([line], [sample])[0]
            return QgsPointXY(float(xy[0]), float(xy[1]))
        e = self.layer.extent()
        rows, cols = self.size
        return QgsPointXY(e.xMinimum() + (sample + 0.5) * e.width() / cols,
                          e.yMaximum() - (line + 0.5) * e.height() / rows)

    def map_to_pixel(self, point):
        """(line, sample) in the original strip of a map point, or None."""
        if self.rectified is not None:
            l, s, f = self.rectified.to_strip([[point.x(), point.y()]])
            return None if f[0] else (float(l[0]), float(s[0]))
        e = self.layer.extent()
        rows, cols = self.size
        return ((e.yMaximum() - point.y()) * rows / e.height() - 0.5,
                (point.x() - e.xMinimum()) * cols / e.width() - 0.5)

    def map_units_per_pixel(self):
        if self.rectified is not None:
            gt = self.rectified.geotransform
            return (gt[1] ** 2 + gt[2] ** 2) ** 0.5
        return self.layer.extent().width() / self.size[1]

    def centre_on(self, line, sample, zoom):
        """Centre the view on the pixel, ``zoom`` screen pixels per image pixel."""
        c = self.pixel_to_map(line, sample)
        w = self.canvas.width() / zoom * self.map_units_per_pixel() / 2
        h = self.canvas.height() / zoom * self.map_units_per_pixel() / 2
        self.canvas.setExtent(QgsRectangle(c.x() - w, c.y() - h, c.x() + w, c.y() + h))
        self.canvas.refresh()

    def screen_point(self, line, sample):
        """Canvas widget coordinates (QPointF) of a strip pixel (for tests and the magnifier)."""
        p = self.canvas.getCoordinateTransform().transform(self.pixel_to_map(line, sample))
        return p.toQPointF()

    # contrast ----------------------------------------------------------------------
    def set_stretch(self, lo, hi):
        if self.layer is None:
            return
        renderer = self.layer.renderer()
        ce = QgsContrastEnhancement(self.layer.dataProvider().dataType(1))
        ce.setContrastEnhancementAlgorithm(QgsContrastEnhancement.ContrastEnhancementAlgorithm.StretchToMinimumMaximum)
        ce.setMinimumValue(float(lo))
        ce.setMaximumValue(float(hi))
        renderer.setContrastEnhancement(ce)
        self.layer.triggerRepaint()

    # markers -----------------------------------------------------------------------
    def set_marker(self, kind, pixel):
        """Show (``pixel`` = (line, sample)) or hide (None) the marker ``kind``."""
        m = self.markers.get(kind)
        if pixel is None:
            if m is not None:
                m.hide()
            return
        if m is None:
            icon, colour, size, width = MARKERS[kind]
            m = QgsVertexMarker(self.canvas)
            m.setIconType(icon)
            m.setColor(QColor(colour))
            m.setIconSize(size)
            m.setPenWidth(width)
            self.markers[kind] = m
        m.setCenter(self.pixel_to_map(*pixel))
        m.show()

    def marker_pixel(self, kind):
        m = self.markers.get(kind)
        if m is None or not m.isVisible():
            return None
        return self.map_to_pixel(m.center())

    def clear_markers(self):
        scene = self.canvas.scene()
        for m in self.markers.values():
            scene.removeItem(m)
        self.markers = {}

    def release(self):
        """Remove the map tool, markers and layer (unload)."""
        self.clear_markers()
        for signal in (self.canvas.extentsChanged, self.canvas.mapCanvasRefreshed):
            try:
                signal.disconnect(self._update_markers)
            except TypeError:
                pass
        self.canvas.unsetMapTool(self.tool)
        self.canvas.setLayers([])
        if self.layer is not None:
            self.layer.deleteLater()
            self.layer = None
