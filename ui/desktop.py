"""The operator's desktop: actions (menu, toolbar), the mission drop handler, the
open mission (its layer group and the measurement dock), the adjustment's layers and
the dock's state in the project. Created by the plugin only when ``iface`` exists."""

import os

from qgis.core import Qgis, QgsApplication, QgsLayerTree, QgsProject
from qgis.gui import QgsCustomDropHandler
from qgis.PyQt.QtCore import QCoreApplication, Qt
from qgis.PyQt.QtGui import QIcon
from qgis.PyQt.QtWidgets import QAction, QFileDialog

from ..core.errors import ThreeLineError
from ..core.io.errors import MissionFileError
from .measurement_dock import PROJECT_SCOPE, MeasurementDock
from .mission_layers import GROUP_PREFIX, MissionLayers
from .session import MissionSession

ICONS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "icons")


def tr(text):
    return QCoreApplication.translate("ThreeLine", text)


def icon(name):
    return QIcon(os.path.join(ICONS, name))


class MissionDropHandler(QgsCustomDropHandler):
    """A dropped ``mission.json`` opens the mission instead of a (JSON) layer."""

    def __init__(self, desktop):
        super().__init__()
        self.desktop = desktop

    def handleFileDrop(self, file):  # noqa: N802 (QGIS API)
        if os.path.basename(file).lower() != "mission.json":
            return False
        self.desktop.open_mission(file)
        return True


class Desktop:
    """Everything of the GUI beyond the toolbox entry."""

    def __init__(self, iface, menu_name, toolbar):
        self.iface = iface
        self.menu_name = menu_name
        self.toolbar = toolbar
        self.actions = []
        self.session = None
        self.layers = None
        self.result_layer_ids = []
        self._restoring = False
        self.dock = MeasurementDock(iface.mainWindow())
        self.dock.hide()
        iface.addDockWidget(Qt.DockWidgetArea.BottomDockWidgetArea, self.dock)
        self.dock.store_changed.connect(self._store_changed)
        self.dock.adjusted.connect(self._adjusted)
        self.dock.point_selected.connect(lambda _p: self.write_state())
        self.drop_handler = MissionDropHandler(self)
        iface.registerCustomDropHandler(self.drop_handler)
        self._add_action("ThreeLineOpenMission", "mission_open.svg", tr("Open mission…"),
                         tr("Open a ThreeLine mission.json: its layers and the measurement dock"),
                         self.open_mission_dialog)
        self.dock_action = self._add_action("ThreeLineMeasurementDockAction", "measure.svg",
                                            tr("Measurement dock"),
                                            tr("Show or hide the three-view measurement dock"), None)
        self.dock_action.setCheckable(True)
        self.dock_action.toggled.connect(self.dock.setVisible)
        self.dock.visibilityChanged.connect(self.dock_action.setChecked)
        self._add_action("ThreeLineAdjustNow", "adjust.svg", tr("Adjust now"),
                         tr("Adjust the measurements of the open mission in the background"),
                         lambda: self.dock.run_adjustment())
        self._add_action("ThreeLineLoadAdjustment", "residuals.svg", tr("Load adjustment results…"),
                         tr("Load an adjustment output folder as residual layers"), self.load_adjustment_dialog)
        self._add_action("ThreeLineAddRasters", "rasters.svg", tr("Add mission rasters…"),
                         tr("Add the rectified, ortho and DTM rasters of the open mission found in a "
                            "results folder to its layer group"), self.add_rasters_dialog)
        QgsProject.instance().readProject.connect(self._project_read)
        QgsProject.instance().layersAdded.connect(self._layers_added)

    def _add_action(self, name, icon_name, text, tip, slot):
        a = QAction(icon(icon_name), text, self.iface.mainWindow())
        a.setObjectName(name)
        a.setToolTip(tip)
        a.setStatusTip(tip)
        if slot is not None:
            a.triggered.connect(lambda _c=False: slot())
        self.iface.addPluginToRasterMenu(self.menu_name, a)
        self.toolbar.addAction(a)
        self.actions.append(a)
        return a

    # mission ---------------------------------------------------------------------
    def open_mission_dialog(self):
        path, _ = QFileDialog.getOpenFileName(self.iface.mainWindow(), tr("Open ThreeLine mission"), "",
                                              "mission.json (mission.json);;JSON (*.json)")
        if path:
            self.open_mission(path)

    def store_path_for(self, mission_path):
        project = QgsProject.instance().fileName() or None
        from ..core.measurement.store import default_store_path
        return default_store_path(mission_path, project, QgsApplication.qgisSettingsDirPath())

    def open_mission(self, path, store_path=None, calibration="", dem=None):
        """Open a mission: its layer group, the dock on its first strip. Returns the
        session, or None after a message naming the problem."""
        try:
            session = MissionSession(path, store_path or self.store_path_for(path), calibration, dem)
        except (ThreeLineError, MissionFileError, ValueError, OSError) as exc:
            self.iface.messageBar().pushMessage("ThreeLine", tr("Cannot open the mission: {0}").format(exc),
                                                Qgis.MessageLevel.Critical)
            return None
        self.close_mission()
        self.session = session
        self.layers = MissionLayers(session)
        self.dock.set_session(session)
        self.dock.show()
        self.write_state()
        return session

    def close_mission(self):
        self._remove_result_layers()
        if self.layers is not None:
            self.layers.remove()
            self.layers = None
        if self.session is not None:
            self.dock.set_session(None)
            self.session.close()
            self.session = None

    def _store_changed(self):
        if self.layers is not None:
            self.layers.refresh_counts()

    # adjustment results --------------------------------------------------------------
    def load_adjustment_dialog(self):
        folder = QFileDialog.getExistingDirectory(self.iface.mainWindow(), tr("Adjustment output folder"))
        if folder:
            self.dock.load_adjustment(folder)

    def _remove_result_layers(self):
        project = QgsProject.instance()
        for i in self.result_layer_ids:
            if project.mapLayer(i) is not None:
                project.removeMapLayer(i)
        self.result_layer_ids = []

    def _adjusted(self, folder):
        """Residual layers of the new adjustment replace the previous ones in the group."""
        from .mission_layers import qgis_crs
        from .residual_layers import check_error_layer, points_layer, residual_layer, trajectory_layer
        if self.layers is None:
            return
        self._remove_result_layers()
        crs = qgis_crs(self.session)
        points = points_layer(self.session, folder, crs)
        for layer in (trajectory_layer(self.session, folder, crs), points, check_error_layer(points),
                      residual_layer(folder)):
            if layer.isValid():
                self.layers.add_group_layer(layer)
                self.result_layer_ids.append(layer.id())
        self.write_state()

    # the mission's rasters -------------------------------------------------------------
    def add_rasters_dialog(self):
        if self.session is None:
            self.iface.messageBar().pushMessage("ThreeLine", tr("Open a mission first"), Qgis.MessageLevel.Info)
            return
        folder = QFileDialog.getExistingDirectory(self.iface.mainWindow(), tr("Results folder of the mission"))
        if folder:
            self.add_rasters(folder)

    def add_rasters(self, folder_or_paths):
        """The mission's rasters (ui/mission_rasters.py) in a results folder, or the
        given GeoTIFFs, into the group, styled; rectified images of a strip also
        become the dock's L1 views of it. Returns the layers added."""
        from .mission_rasters import belongs_to, find_products, product_metadata, raster_layer
        if self.layers is None:
            return []
        if isinstance(folder_or_paths, (str, os.PathLike)) and os.path.isdir(folder_or_paths):
            found = find_products(folder_or_paths, self.session)
        else:
            paths = [folder_or_paths] if isinstance(folder_or_paths, (str, os.PathLike)) else folder_or_paths
            found = [(os.path.abspath(p), md) for p in paths
                     for md in [product_metadata(p)] if md is not None and belongs_to(md, self.session)]
        have = self.layers.raster_sources()
        added = []
        for path, md in found:
            if os.path.normcase(path) in have:
                continue
            layer = raster_layer(path, md)
            if not layer.isValid():
                self.iface.messageBar().pushMessage("ThreeLine", tr("Cannot read the raster {0}").format(path),
                                                    Qgis.MessageLevel.Warning)
                continue
            self._adopt_raster(layer, path, md)
            added.append(layer)
        if not found and isinstance(folder_or_paths, (str, os.PathLike)):
            self.iface.messageBar().pushMessage(
                "ThreeLine", tr("No rectified, ortho or DTM raster of this mission in {0}").format(folder_or_paths),
                Qgis.MessageLevel.Info)
        self.write_state()
        return added

    def _adopt_raster(self, layer, path, md):
        self.layers.add_raster_layer(layer)
        if md.get("THREELINE_PRODUCT") == "rectified" and md.get("THREELINE_CHANNEL"):
            self.dock.add_rectified(md.get("THREELINE_STRIP", ""), md["THREELINE_CHANNEL"], path)

    def _layers_added(self, layers):
        """A raster of the open mission loaded by the plugin's algorithms (or by hand)
        goes into the group with its style, once the layer tree holds it."""
        from qgis.core import QgsRasterLayer
        from qgis.PyQt.QtCore import QTimer
        if self.layers is None:
            return
        ids = [lay.id() for lay in layers if isinstance(lay, QgsRasterLayer) and lay.id() not in self.layers.layer_ids]
        if ids:
            QTimer.singleShot(0, lambda: self._adopt_added(ids))

    def _adopt_added(self, ids):
        from .mission_rasters import belongs_to, product_metadata, style_raster
        if self.layers is None:
            return
        for i in ids:
            layer = QgsProject.instance().mapLayer(i)
            if layer is None or i in self.layers.layer_ids:
                continue
            path = layer.source().split("|")[0]
            md = product_metadata(path)
            if md is not None and belongs_to(md, self.session):
                style_raster(layer, md)
                self._adopt_raster(layer, os.path.abspath(path), md)
        self.write_state()

    # project state -------------------------------------------------------------------
    def write_state(self):
        p = QgsProject.instance()
        if self.session is not None and not self._restoring:
            p.writeEntry(PROJECT_SCOPE, "mission", self.session.mission_path)
            p.writeEntry(PROJECT_SCOPE, "store", self.session.store.path)
            p.writeEntry(PROJECT_SCOPE, "rasters", sorted(self.layers.raster_sources()) if self.layers else [])
            self.dock.write_state(p)

    def _project_read(self, *_):
        p = QgsProject.instance()
        mission, ok = p.readEntry(PROJECT_SCOPE, "mission", "")
        store, _ = p.readEntry(PROJECT_SCOPE, "store", "")
        if ok and mission and os.path.exists(mission):
            # the saved group (memory layers saved empty) is rebuilt from the mission
            root = p.layerTreeRoot()
            for g in [g for g in root.children() if QgsLayerTree.isGroup(g) and g.name().startswith(GROUP_PREFIX)]:
                p.removeMapLayers([n.layerId() for n in g.findLayers()])
                root.removeChildNode(g)
            self._restoring = True           # opening writes the state: keep the project's
            try:
                if self.open_mission(mission, store or None) is not None:
                    rasters, _ = p.readListEntry(PROJECT_SCOPE, "rasters", [])
                    self.add_rasters([r for r in rasters if os.path.isfile(r)])
                    self.dock.read_state(p)
            finally:
                self._restoring = False

    def unload(self):
        for signal, slot in ((QgsProject.instance().readProject, self._project_read),
                             (QgsProject.instance().layersAdded, self._layers_added)):
            try:
                signal.disconnect(slot)
            except TypeError:
                pass
        self.dock.release()
        self.close_mission()
        self.iface.unregisterCustomDropHandler(self.drop_handler)
        for a in self.actions:
            self.iface.removePluginRasterMenu(self.menu_name, a)
            self.toolbar.removeAction(a)
            a.deleteLater()
        self.actions = []
        self.iface.removeDockWidget(self.dock)
        self.dock.setParent(None)
        self.dock.deleteLater()
        self.dock = None
