"""Make ``import threeline`` work for the standalone scripts (demo, quicklooks, bench).

The repository root is the plugin folder, so the package is importable only through a
folder holding a ``threeline`` link to it: ``make`` puts the QGIS profile's plugins
folder on PYTHONPATH; otherwise :func:`import_threeline` makes ``build/pythonpath/
threeline`` and puts that folder first on ``sys.path``.
"""
import os
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def import_threeline():
    try:
        import threeline  # noqa: F401
    except ImportError:
        folder = os.path.join(REPO, "build", "pythonpath")
        os.makedirs(folder, exist_ok=True)
        link = os.path.join(folder, "threeline")
        if not os.path.lexists(link):
            os.symlink(REPO, link)
        sys.path.insert(0, folder)
