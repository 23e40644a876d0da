"""The plugin in the real QGIS desktop (qgis.bin under Xvfb), via
scripts/check_desktop_load.py: load/start through qgis.utils, Raster menu,
toolbar, toolbox action, unload leaves nothing, no errors in the message log."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.qgis, pytest.mark.slow]

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "check_desktop_load.py"


@pytest.mark.skipif(shutil.which("xvfb-run") is None or not os.path.exists("/usr/bin/qgis.bin"),
                    reason="needs xvfb-run and the QGIS desktop")
def test_plugin_loads_and_unloads_in_qgis_desktop():
    proc = subprocess.run([sys.executable, str(SCRIPT)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True, timeout=400)
    result = json.loads(proc.stdout)
    assert result.get("exception") is None, result
    assert result["messages"] == [], result["messages"]
    failed = [name for name, passed in result["checks"].items() if not passed]
    assert failed == [], result
    assert {"started", "raster_menu", "toolbar", "toolbox_opened", "no_provider_after_unload",
            "no_menu_after_unload", "no_toolbar_after_unload"} <= set(result["checks"])
    assert result["ok"] is True
    assert proc.returncode == 0
