"""The plugin object QGIS creates through ``classFactory``.

``iface`` is None under qgis_process, which only calls ``initProcessing()``. The
translation of the user's QGIS locale, i18n/threeline_<locale>.qm (made by
``make translations`` from a translated copy of i18n/threeline.ts), is installed when
the plugin is created and removed on unload.
"""

import os

from qgis.core import QgsApplication
from qgis.PyQt.QtCore import QCoreApplication, QSettings, QTranslator
from qgis.PyQt.QtGui import QIcon
from qgis.PyQt.QtWidgets import QAction

from ..processing.provider import PROVIDER_ID, ThreeLineProvider

PLUGIN_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ICON_PATH = os.path.join(PLUGIN_DIR, "icons", "threeline.svg")
I18N_DIR = os.path.join(PLUGIN_DIR, "i18n")
MENU_NAME = "&ThreeLine"
TOOLBAR_OBJECT_NAME = "ThreeLineToolbar"


def tr(text):
    return QCoreApplication.translate("ThreeLinePlugin", text)


def user_locale():
    """QGIS's user interface locale ("de", "pt_BR", ...; "en" when none is set)."""
    value = QSettings().value("locale/userLocale", "") or "en"
    return str(value)


def translation_file(locale, folder=I18N_DIR):
    """i18n/threeline_<locale>.qm, else the one of the language alone (pt_BR -> pt), or None."""
    for name in (locale, locale.split("_")[0]):
        path = os.path.join(folder, "threeline_{}.qm".format(name))
        if name and os.path.isfile(path):
            return path
    return None


class ThreeLinePlugin:
    def __init__(self, iface=None):
        self.iface = iface
        self.provider = None
        self.actions = []
        self.toolbar = None
        self.desktop = None
        self.translator = None
        self.load_translation()

    # -- Translation ------------------------------------------------------------
    def load_translation(self, locale=None, folder=I18N_DIR):
        """Install the translator of ``locale`` (default QGIS's) when its .qm exists;
        returns the file loaded or None."""
        self.unload_translation()
        path = translation_file(locale or user_locale(), folder)
        if path is None:
            return None
        translator = QTranslator()
        if not translator.load(path):
            return None
        QCoreApplication.installTranslator(translator)
        self.translator = translator
        return path

    def unload_translation(self):
        if self.translator is not None:
            QCoreApplication.removeTranslator(self.translator)
            self.translator = None

    # -- Processing -----------------------------------------------------------
    def initProcessing(self):  # noqa: N802 (QGIS API name)
        """Register the provider once; calling it again is a no-op."""
        registry = QgsApplication.processingRegistry()
        if self.provider is not None and registry.providerById(PROVIDER_ID) is self.provider:
            return
        if registry.providerById(PROVIDER_ID) is not None:
            # Someone else (another instance of this plugin) owns the id: the
            # registry would delete a duplicate, so do not add one.
            return
        provider = ThreeLineProvider()
        if registry.addProvider(provider):
            self.provider = provider
            provider.refreshAlgorithms()     # now with the models (their children need the registered provider)

    # -- GUI ------------------------------------------------------------------
    def initGui(self):  # noqa: N802 (QGIS API name)
        self.initProcessing()
        if self.iface is None:
            return
        try:
            self._build_gui()
        except Exception:
            # QGIS drops a plugin whose initGui() fails without calling unload()
            self.unload()
            raise

    def _build_gui(self):
        main_window = self.iface.mainWindow()
        action = QAction(QIcon(ICON_PATH), tr("ThreeLine tools…"), main_window)
        action.setObjectName("ThreeLineOpenToolbox")
        action.setToolTip(tr("Open the Processing toolbox on the ThreeLine algorithms"))
        action.triggered.connect(self.open_toolbox)
        self.actions.append(action)
        self.iface.addPluginToRasterMenu(MENU_NAME, action)

        self.toolbar = self.iface.addToolBar(tr("ThreeLine"))
        self.toolbar.setObjectName(TOOLBAR_OBJECT_NAME)
        self.toolbar.addAction(action)

        from ..ui.desktop import Desktop     # the desktop only with a GUI, never under qgis_process
        self.desktop = Desktop(self.iface, MENU_NAME, self.toolbar)

    def open_toolbox(self):
        """Show the Processing toolbox with its search box set to 'threeline'."""
        try:
            from qgis.utils import plugins
        except ImportError:  # pragma: no cover
            return False
        processing_plugin = plugins.get("processing")
        toolbox = getattr(processing_plugin, "toolbox", None)
        if toolbox is None:
            return False
        action = getattr(processing_plugin, "toolboxAction", None)
        if action is not None:
            action.setChecked(True)
        toolbox.setUserVisible(True)
        toolbox.searchBox.setText(PROVIDER_ID)
        return True

    def unload(self):
        if self.desktop is not None:
            self.desktop.unload()
            self.desktop = None
        if self.iface is not None:
            for action in self.actions:
                self.iface.removePluginRasterMenu(MENU_NAME, action)
                action.deleteLater()
            if self.toolbar is not None:
                self.iface.mainWindow().removeToolBar(self.toolbar)
                self.toolbar.setParent(None)
                self.toolbar.deleteLater()
        self.actions = []
        self.toolbar = None
        if self.provider is not None:
            registry = QgsApplication.processingRegistry()
            if registry.providerById(PROVIDER_ID) is self.provider:
                registry.removeProvider(self.provider)
            self.provider = None
        self.unload_translation()
