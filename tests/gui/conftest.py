"""GUI tests of the operator's desktop (pytest-qgis, offscreen): the fake iface of
tests/integration, the simulated mission (made once per session)."""
import importlib.util
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "core"))      # sim_fixtures (session cache of missions)
sys.path.insert(0, str(HERE))                      # desk_helpers

from desk_helpers import flush  # noqa: E402

_spec = importlib.util.spec_from_file_location("threeline_tests_fake_iface_gui",
                                               HERE.parent / "integration" / "fake_iface.py")
_fake = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_fake)


DesktopIface = _fake.FakeIface      # with dock widgets and drop handlers


@pytest.fixture(scope="session")
def desk_mission(tmp_path_factory):
    """A turbulent ``mini`` mission, 1100 lines, 60 points: (folder, summary)."""
    from sim_fixtures import make_mission
    return make_mission(tmp_path_factory, "desk", n_lines=1100, n_points=60)


@pytest.fixture()
def desk_iface(qgis_iface, qgis_canvas):
    from qgis.PyQt.QtWidgets import QMainWindow
    window = QMainWindow()
    window.resize(1400, 900)
    iface = DesktopIface(qgis_canvas, qgis_iface.messageBar(), window)
    yield iface
    window.deleteLater()
    flush()


@pytest.fixture()
def plugin(desk_iface, qgis_new_project):
    """The plugin with a GUI (initGui on the desktop iface); unloaded after the test."""
    from qgis.core import QgsApplication
    from threeline.plugin.threeline_plugin import ThreeLinePlugin
    registry = QgsApplication.processingRegistry()
    had_provider = registry.providerById("threeline") is not None
    p = ThreeLinePlugin(desk_iface)
    p.initGui()
    desk_iface.mainWindow().show()
    yield p
    p.unload()
    flush()
    assert had_provider or registry.providerById("threeline") is None
