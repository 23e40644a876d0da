"""Write the help page of every algorithm, docs/help/<name>.html (``helpUrl()``).

The pages are made from the algorithms themselves (processing/help_pages.py: help text,
parameters as the dialog lists them, outputs), so rerun this after changing a
parameter or a help text; tests/integration/test_dialogs.py fails on a stale page.

Usage: .venv/bin/python scripts/help_pages.py [--out docs/help]
(with QGIS's Python; QT_QPA_PLATFORM=offscreen is set when no display is given)
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from threeline_path import REPO, import_threeline  # noqa: E402


def write_pages(out):
    from threeline.core.io.atomic import atomic_path
    from threeline.processing.help_pages import help_page_html
    from threeline.processing.provider import ALGORITHMS

    os.makedirs(out, exist_ok=True)
    written = []
    for cls in ALGORITHMS:
        alg = cls()
        alg.initAlgorithm()
        path = os.path.join(out, "{}.html".format(alg.name()))
        text = help_page_html(alg)
        with atomic_path(path) as tmp:
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(text)
        written.append(path)
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(REPO, "docs", "help"))
    args = ap.parse_args(argv)
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    import_threeline()
    from qgis.core import QgsApplication
    app = QgsApplication([], False)
    app.initQgis()
    for path in write_pages(args.out):
        print("help page:", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
