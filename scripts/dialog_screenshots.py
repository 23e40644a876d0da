"""Screenshots of Processing dialogs as a user opens them from the toolbox.

A QGIS application (offscreen, or the X display of Xvfb when DISPLAY is set) with the
Processing framework and the ThreeLine provider; each algorithm's dialog is built by
Processing itself (``processing.createAlgorithmDialog``) and grabbed into a PNG:
the parameters on the left (the expert ones folded under "Advanced Parameters"),
the help text rendered on the right. Writes ``dialog_<name>.png`` into ``--out``
(default docs/img) for ``--algorithms`` (default aerotriangulate).

Usage: make profile, then
  QT_QPA_PLATFORM=offscreen .venv/bin/python scripts/dialog_screenshots.py [--out docs/img]
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from threeline_path import REPO, import_threeline  # noqa: E402


def _settle(app, seconds=0.5):
    t0 = time.time()
    while time.time() - t0 < seconds:
        app.processEvents()
        time.sleep(0.02)


def shoot(names, out, size=(1280, 780)):
    from qgis.core import QgsApplication
    from qgis.PyQt.QtCore import QCoreApplication
    from qgis.PyQt.QtWidgets import QSplitter

    sys.path.insert(0, "/usr/share/qgis/python/plugins")
    from processing.core.Processing import Processing
    from processing.gui.AlgorithmDialog import AlgorithmDialog

    from threeline.core.io.atomic import atomic_path
    from threeline.processing.provider import ThreeLineProvider

    Processing.initialize()
    registry = QgsApplication.processingRegistry()
    if registry.providerById("threeline") is None:
        registry.addProvider(ThreeLineProvider())
    app = QCoreApplication.instance()
    written = []
    os.makedirs(out, exist_ok=True)
    for name in names:
        alg = registry.createAlgorithmById("threeline:" + name)
        if alg is None:
            raise SystemExit("dialog_screenshots: no algorithm threeline:{}".format(name))
        # what processing.createAlgorithmDialog builds, without the desktop's main window
        dialog = AlgorithmDialog(alg, False, None)
        dialog.show()
        _settle(app, 0.2)
        dialog.resize(*size)              # after show(): the dialog restores its saved geometry
        for splitter in dialog.findChildren(QSplitter):   # room for the help beside the parameters
            splitter.setSizes([size[0] * 6 // 11, size[0] * 5 // 11])
        _settle(app)
        path = os.path.join(out, "dialog_{}.png".format(name))
        with atomic_path(path) as tmp:
            if not dialog.grab().save(tmp, "PNG"):
                raise SystemExit("dialog_screenshots: cannot write " + path)
        written.append(path)
        dialog.close()
        dialog.deleteLater()
        _settle(app, 0.2)
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(REPO, "docs", "img"))
    ap.add_argument("--algorithms", nargs="+", default=["aerotriangulate"])
    args = ap.parse_args(argv)
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    import_threeline()
    from qgis.core import QgsApplication

    app = QgsApplication([], True)
    app.initQgis()
    for path in shoot(args.algorithms, args.out):
        print("dialog screenshot:", path, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
