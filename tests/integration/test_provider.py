"""Provider registration and plugin load/unload (in-process, pytest-qgis)."""

import importlib.util
import os
import sys
from pathlib import Path

import pytest
from qgis.core import QgsApplication
from qgis.PyQt.QtCore import QCoreApplication, QEvent
from qgis.PyQt.QtWidgets import QAction, QMenu, QToolBar

pytestmark = pytest.mark.qgis

spec = importlib.util.spec_from_file_location("threeline_tests_fake_iface", Path(__file__).with_name("fake_iface.py"))
fake_iface = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fake_iface)


def _flush_deletes():
    QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    QCoreApplication.processEvents()


def _threeline_providers():
    return [p for p in QgsApplication.processingRegistry().providers() if p.id() == "threeline"]


@pytest.fixture()
def iface(qgis_iface, qgis_parent, qgis_canvas):
    from qgis.PyQt.QtWidgets import QMainWindow

    window = QMainWindow()
    iface = fake_iface.FakeIface(qgis_canvas, qgis_iface.messageBar(), window)
    yield iface
    window.deleteLater()
    _flush_deletes()


def test_classfactory_is_lazy_and_builds_plugin(qgis_app):
    import threeline

    plugin = threeline.classFactory(None)
    assert type(plugin).__name__ == "ThreeLinePlugin"
    assert plugin.iface is None


def test_core_import_does_not_need_qgis():
    # threeline/__init__ must not import qgis at module level
    import ast

    import threeline

    tree = ast.parse(Path(threeline.__file__).read_text())
    top_imports = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert top_imports == []


def test_provider_registration_is_idempotent(no_threeline_provider):
    from threeline.plugin.threeline_plugin import ThreeLinePlugin

    plugin = ThreeLinePlugin(None)
    plugin.initProcessing()
    first = plugin.provider
    plugin.initProcessing()
    assert plugin.provider is first
    assert len(_threeline_providers()) == 1

    # a second plugin instance must not add (or delete) a duplicate
    other = ThreeLinePlugin(None)
    other.initProcessing()
    assert other.provider is None
    assert _threeline_providers() == [first]
    other.unload()
    assert _threeline_providers() == [first]

    plugin.unload()
    assert _threeline_providers() == []
    assert plugin.provider is None


def test_provider_lists_algorithms(no_threeline_provider):
    from threeline.plugin.threeline_plugin import ThreeLinePlugin
    from threeline.processing.provider import ALGORITHMS, load_models

    plugin = ThreeLinePlugin(None)
    plugin.initProcessing()
    try:
        provider = QgsApplication.processingRegistry().providerById("threeline")
        assert provider.name() == "ThreeLine"
        assert not provider.icon().isNull()
        ids = sorted(a.id() for a in provider.algorithms())
        assert "threeline:validatemission" in ids
        assert len(ids) == len(ALGORITHMS) + len(load_models())
        assert "threeline:chain" in ids        # the shipped model (models/threeline_chain.model3)
        alg = QgsApplication.processingRegistry().algorithmById("threeline:validatemission")
        assert alg is not None
        assert [p.name() for p in alg.parameterDefinitions()] == ["MISSION", "OUTPUT"]
        assert {o.name() for o in alg.outputDefinitions()} == {"OUTPUT", "OK", "N_PROBLEMS"}
        assert alg.shortHelpString()
    finally:
        plugin.unload()


def test_init_gui_and_unload_leave_nothing(no_threeline_provider, iface):
    from threeline.plugin.threeline_plugin import ThreeLinePlugin

    window = iface.mainWindow()
    actions_before = set(map(id, window.findChildren(QAction)))
    toolbars_before = len(window.findChildren(QToolBar))

    plugin = ThreeLinePlugin(iface)
    plugin.initGui()
    assert len(_threeline_providers()) == 1
    submenus = [a.menu() for a in iface.rasterMenu().actions() if a.menu() is not None]
    assert [m.title() for m in submenus] == ["&ThreeLine"]
    assert [a.objectName() for a in submenus[0].actions()] == [
        "ThreeLineOpenToolbox", "ThreeLineOpenMission", "ThreeLineMeasurementDockAction", "ThreeLineAdjustNow",
        "ThreeLineLoadAdjustment", "ThreeLineAddRasters"]
    assert all(not a.icon().isNull() and a.toolTip() for a in submenus[0].actions())
    toolbars = window.findChildren(QToolBar, "ThreeLineToolbar")
    assert len(toolbars) == 1 and toolbars[0].actions() == plugin.actions + plugin.desktop.actions
    assert len(iface.drop_handlers) == 1

    plugin.unload()
    _flush_deletes()
    assert _threeline_providers() == []
    assert iface.rasterMenu().actions() == []
    assert [m for m in window.findChildren(QMenu) if m.title() == "&ThreeLine"] == []
    assert window.findChildren(QToolBar, "ThreeLineToolbar") == []
    assert len(window.findChildren(QToolBar)) == toolbars_before
    leftovers = [a for a in window.findChildren(QAction)
                 if id(a) not in actions_before and a.objectName().startswith("ThreeLine")]
    assert leftovers == []
    assert plugin.actions == [] and plugin.toolbar is None and plugin.desktop is None
    assert iface.drop_handlers == []


def test_load_through_qgis_utils(no_threeline_provider, iface, monkeypatch):
    """startPlugin/unloadPlugin as QGIS does it, with errors caught in the message log."""
    import qgis.utils
    from qgis.core import Qgis

    messages = []

    def on_message(message, tag, level):
        if level >= Qgis.MessageLevel.Critical or "python" in tag.lower():
            messages.append((tag, message))

    log = QgsApplication.messageLog()
    log.messageReceived.connect(on_message)
    monkeypatch.setattr(qgis.utils, "iface", iface)
    # errors would open a modal stack-trace dialog and hang the test: record them
    monkeypatch.setattr(qgis.utils, "open_stack_dialog",
                        lambda t, v, tb, msg, pop_error=True: messages.append(
                            ("stack dialog", "{}: {!r}".format(msg, v))))
    # discover the plugin as QGIS does: plugin_paths -> metadata.txt -> available_plugins
    plugins_dir = os.path.dirname(importlib.util.find_spec("threeline").submodule_search_locations[0])
    monkeypatch.setattr(qgis.utils, "plugin_paths", [plugins_dir])
    monkeypatch.setattr(qgis.utils, "available_plugins", list(qgis.utils.available_plugins))
    qgis.utils.updateAvailablePlugins()
    assert "threeline" in qgis.utils.available_plugins
    assert qgis.utils.pluginMetadata("threeline", "name") == "ThreeLine"
    assert qgis.utils.pluginMetadata("threeline", "hasProcessingProvider") == "yes"
    # Load from scratch as QGIS does (loadPlugin tracks the modules it imports and
    # unloadPlugin drops them); the modules of other tests are put back afterwards.
    saved_modules = {k: v for k, v in sys.modules.items() if k == "threeline" or k.startswith("threeline.")}
    for name in saved_modules:
        del sys.modules[name]
    try:
        assert qgis.utils.loadPlugin("threeline"), messages
        assert qgis.utils.startPlugin("threeline"), messages
        assert "threeline" in qgis.utils.active_plugins
        assert len(_threeline_providers()) == 1
        assert any(a.menu() is not None and a.menu().title() == "&ThreeLine" for a in iface.rasterMenu().actions())
        assert qgis.utils.unloadPlugin("threeline"), messages
        _flush_deletes()
        assert "threeline" not in qgis.utils.active_plugins
        assert "threeline.plugin.threeline_plugin" not in sys.modules
        assert _threeline_providers() == []
        assert iface.rasterMenu().actions() == []
    finally:
        log.messageReceived.disconnect(on_message)
        sys.modules.update(saved_modules)
    assert messages == []


def test_enum_parameters_left_out_take_their_default_string(qgis_app):
    """Every static-string enum of every algorithm: a call that leaves it out gets the
    documented default (INS_METHOD=ekf, BLUNDER_HANDLING=data-snooping, ...), not the
    first option, and a given string or index is honoured."""
    from qgis.core import QgsProcessingContext, QgsProcessingParameterEnum

    from threeline.processing.provider import ALGORITHMS

    context = QgsProcessingContext()
    checked = 0
    for cls in ALGORITHMS:
        alg = cls()
        alg.initAlgorithm()
        for p in alg.parameterDefinitions():
            if not isinstance(p, QgsProcessingParameterEnum) or not p.usesStaticStrings():
                continue
            options = p.options()
            default = p.defaultValue()
            assert default in options, (alg.name(), p.name(), default)
            assert alg.enum_value({}, p.name(), options, context) == default, (alg.name(), p.name())
            last = options[-1]
            assert alg.enum_value({p.name(): last}, p.name(), options, context) == last
            assert alg.enum_value({p.name(): len(options) - 1}, p.name(), options, context) == last
            checked += 1
    assert checked >= 8
