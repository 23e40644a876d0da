#!/usr/bin/env python3
"""Load the plugin in the real QGIS desktop (under Xvfb) and check it.

Launcher (plain Python, e.g. /usr/bin/python3 scripts/check_desktop_load.py):
creates a throwaway profile whose plugins folder holds a `threeline` symlink
to this checkout, starts `xvfb-run -a qgis.bin --code <this file>` and reads the
result. Exit code 0 when every check passed; the result JSON is printed.

Inside QGIS (THREELINE_DESKTOP_RESULT set): once the event loop runs, loads and
starts the plugin through qgis.utils, checks the ThreeLine menu under Raster,
the toolbar, the provider and the toolbox action, unloads it, checks that
nothing is left, records every Critical / Python error message of the
message log, writes the result JSON and quits QGIS.
"""

import json
import os
import sys
import traceback

RESULT_ENV = "THREELINE_DESKTOP_RESULT"


# --------------------------------------------------------------- inside QGIS
def _run_checks():
    from qgis.core import Qgis, QgsApplication
    from qgis.PyQt.QtCore import QCoreApplication, QEvent
    from qgis.PyQt.QtWidgets import QToolBar

    import qgis.utils

    iface = qgis.utils.iface
    result = {"checks": {}, "messages": [], "exception": None}
    checks = result["checks"]

    def on_message(message, tag, level):
        if level >= Qgis.MessageLevel.Critical or "python" in (tag or "").lower():
            result["messages"].append({"tag": tag, "level": int(level), "message": message})

    def flush():
        QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
        QCoreApplication.processEvents()

    def threeline_menus():
        return [a.menu() for a in iface.rasterMenu().actions()
                if a.menu() is not None and a.menu().title() == "&ThreeLine"]

    def no_stack_dialog(type_, value, tb, msg, pop_error=True):
        # qgis.utils would open a modal stack-trace dialog (no active window under Xvfb)
        result["messages"].append({"tag": "stack dialog", "level": -1,
                                   "message": "{}: {}: {}".format(msg, type_.__name__, value)})

    saved_dialog = qgis.utils.open_stack_dialog
    qgis.utils.open_stack_dialog = no_stack_dialog
    log = QgsApplication.messageLog()
    log.messageReceived.connect(on_message)
    registry = QgsApplication.processingRegistry()
    try:
        checks["available"] = "threeline" in qgis.utils.available_plugins
        checks["not_active_before"] = "threeline" not in qgis.utils.active_plugins
        checks["loaded"] = bool(qgis.utils.loadPlugin("threeline"))
        checks["started"] = bool(qgis.utils.startPlugin("threeline"))
        checks["active"] = "threeline" in qgis.utils.active_plugins
        checks["provider"] = registry.providerById("threeline") is not None
        checks["algorithm"] = registry.algorithmById("threeline:validatemission") is not None
        menus = threeline_menus()
        checks["raster_menu"] = len(menus) == 1 and len(menus[0].actions()) >= 1
        toolbars = iface.mainWindow().findChildren(QToolBar, "ThreeLineToolbar")
        checks["toolbar"] = len(toolbars) == 1 and len(toolbars[0].actions()) >= 1
        if menus and menus[0].actions():
            menus[0].actions()[0].trigger()
            QCoreApplication.processEvents()
            toolbox = getattr(qgis.utils.plugins.get("processing"), "toolbox", None)
            checks["toolbox_opened"] = bool(toolbox is not None and toolbox.isUserVisible()
                                            and toolbox.searchBox.text() == "threeline")
        checks["unloaded"] = bool(qgis.utils.unloadPlugin("threeline"))
        flush()
        checks["no_provider_after_unload"] = registry.providerById("threeline") is None
        checks["no_menu_after_unload"] = threeline_menus() == []
        checks["no_toolbar_after_unload"] = iface.mainWindow().findChildren(QToolBar, "ThreeLineToolbar") == []
        checks["not_active_after_unload"] = "threeline" not in qgis.utils.active_plugins
    except Exception:  # noqa: BLE001 -- reported in the result
        result["exception"] = traceback.format_exc()
    finally:
        QCoreApplication.processEvents()
        log.messageReceived.disconnect(on_message)
        qgis.utils.open_stack_dialog = saved_dialog
    result["ok"] = (result["exception"] is None and not result["messages"]
                    and bool(checks) and all(checks.values()))
    return result


def _in_qgis_main():
    from qgis.PyQt.QtCore import QTimer

    def go():
        try:
            result = _run_checks()
        except Exception:  # noqa: BLE001
            result = {"ok": False, "exception": traceback.format_exc()}
        with open(os.environ[RESULT_ENV], "w", encoding="utf-8") as f:
            json.dump(result, f, indent=2)
        sys.stdout.flush()
        os._exit(0)  # skip QGIS's shutdown dialogs

    QTimer.singleShot(2000, go)


# --------------------------------------------------------------- launcher
def launch(qgis_bin="/usr/bin/qgis.bin", timeout=300, keep=None, code=None, env_extra=None,
           screen="1280x1024x24"):
    """Run ``code`` (default: this file's checks) in the QGIS desktop under Xvfb with a
    throwaway profile holding the plugin; returns the result JSON the code wrote to
    $THREELINE_DESKTOP_RESULT. ``env_extra``: more environment for QGIS."""
    import shutil
    import subprocess
    import tempfile

    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if shutil.which("xvfb-run") is None or not os.path.exists(qgis_bin):
        return {"ok": False, "exception": "xvfb-run or {} not installed".format(qgis_bin)}
    work = keep or tempfile.mkdtemp(prefix="threeline-desktop-")
    profiles = os.path.join(work, "profiles-root")
    plugins = os.path.join(profiles, "profiles", "default", "python", "plugins")
    os.makedirs(plugins, exist_ok=True)
    link = os.path.join(plugins, "threeline")
    if not os.path.lexists(link):
        os.symlink(repo, link)
    runtime = os.path.join(work, "xdg-runtime")
    os.makedirs(runtime, mode=0o700, exist_ok=True)
    result_path = os.path.join(work, "result.json")
    env = dict(os.environ)
    env.pop("QT_QPA_PLATFORM", None)  # a real X server (Xvfb)
    env.pop("QGIS_CUSTOM_CONFIG_PATH", None)
    env.update({RESULT_ENV: result_path, "XDG_RUNTIME_DIR": runtime, "HOME": work})
    env.update(env_extra or {})
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 " + screen, qgis_bin,
           "--profiles-path", profiles, "--nologo", "--noversioncheck",
           "--code", os.path.abspath(code or __file__)]
    try:
        proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, timeout=timeout)
        output = proc.stdout
    except subprocess.TimeoutExpired as exc:
        output = (exc.stdout or b"").decode("utf-8", "replace") if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        return {"ok": False, "exception": "QGIS did not finish within {} s".format(timeout), "output": output[-4000:]}
    if not os.path.exists(result_path):
        return {"ok": False, "exception": "QGIS wrote no result", "output": output[-4000:]}
    with open(result_path, encoding="utf-8") as f:
        result = json.load(f)
    result["output_tail"] = output[-2000:]
    if keep is None:
        shutil.rmtree(work, ignore_errors=True)
    return result


def main():
    result = launch()
    print(json.dumps(result, indent=2))
    return 0 if result.get("ok") else 1


if os.environ.get(RESULT_ENV) and "qgis.utils" in sys.modules:
    _in_qgis_main()
elif __name__ == "__main__":
    sys.exit(main())
