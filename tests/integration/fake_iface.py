"""A QgisInterface stand-in with the parts of QgisInterface the plugin uses.

pytest-qgis's mock iface has no Raster menu; this one adds a real QMenu
"&Raster" and mirrors QGIS's addPluginToRasterMenu/removePluginRasterMenu
(the sub-menu disappears with its last action) and addToolBar (a real QToolBar
added to the main window); dock widgets go into the main window, custom drop
handlers into ``drop_handlers``.
"""

from pytest_qgis.qgis_interface import QgisInterface
from qgis.PyQt.QtWidgets import QMenu, QToolBar


class FakeIface(QgisInterface):
    def __init__(self, canvas, message_bar, main_window):
        super().__init__(canvas, message_bar, main_window)
        self._raster_menu = QMenu("&Raster", main_window)
        main_window.menuBar().addMenu(self._raster_menu)
        self.drop_handlers = []

    def rasterMenu(self):  # noqa: N802
        return self._raster_menu

    def _submenu(self, name, create):
        for action in self._raster_menu.actions():
            menu = action.menu()
            if menu is not None and menu.title() == name:
                return menu
        return self._raster_menu.addMenu(name) if create else None

    def addPluginToRasterMenu(self, name, action):  # noqa: N802
        self._submenu(name, True).addAction(action)

    def removePluginRasterMenu(self, name, action):  # noqa: N802
        menu = self._submenu(name, False)
        if menu is None:
            return
        menu.removeAction(action)
        if not menu.actions():
            self._raster_menu.removeAction(menu.menuAction())
            menu.deleteLater()

    def addToolBar(self, name):  # noqa: N802
        toolbar = self.mainWindow().addToolBar(name)
        self._toolbars[name] = toolbar
        return toolbar

    def toolbars(self):
        return self.mainWindow().findChildren(QToolBar)

    def addDockWidget(self, area, dock):  # noqa: N802
        self.mainWindow().addDockWidget(area, dock)

    def removeDockWidget(self, dock):  # noqa: N802
        self.mainWindow().removeDockWidget(dock)

    def registerCustomDropHandler(self, handler):  # noqa: N802
        self.drop_handlers.append(handler)

    def unregisterCustomDropHandler(self, handler):  # noqa: N802
        self.drop_handlers.remove(handler)
