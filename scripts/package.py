"""Build the plugin zip for the QGIS plugin repository: ``make package``.

Writes ``build/threeline-<version>.zip`` (version from metadata.txt) holding one top
folder ``threeline/``: metadata.txt, __init__.py, LICENSE, README.md and the folders
core/ plugin/ processing/ ui/ icons/ data/ docs/ (with the help pages docs/help/)
i18n/ styles/ models/. Files are those git tracks (so no
caches, build outputs or local files), or, outside a git checkout, every file of those
folders except caches. Tests, bench, scripts, the Makefile and CI files stay out.
The zip is written to a temporary file and renamed; its size is printed.

Usage: python3 scripts/package.py [--out build] [--repo .]
"""
import argparse
import configparser
import os
import subprocess
import sys
import zipfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from threeline_path import import_threeline  # noqa: E402

import_threeline()
from threeline.core.io.atomic import atomic_path  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "threeline"
TOP_FILES = ["metadata.txt", "__init__.py", "LICENSE", "README.md"]
TOP_FOLDERS = ["core", "plugin", "processing", "ui", "icons", "data", "docs", "i18n", "styles", "models"]
EXCLUDED_PARTS = {"__pycache__", ".pytest_cache", ".git", "__MACOSX"}
EXCLUDED_SUFFIXES = (".pyc", ".pyo", ".orig", ".rej", "~")
# the plugin repository refuses larger uploads
MAX_BYTES = 25_000_000


def plugin_version(repo=REPO):
    parser = configparser.ConfigParser(interpolation=None)
    parser.optionxform = str
    with open(os.path.join(repo, "metadata.txt"), encoding="utf-8") as f:
        parser.read_file(f)
    return parser["general"]["version"].strip()


def _wanted(rel):
    parts = rel.split("/")
    if parts[0] not in TOP_FOLDERS and rel not in TOP_FILES:
        return False
    return not (EXCLUDED_PARTS & set(parts)) and not rel.endswith(EXCLUDED_SUFFIXES)


def package_files(repo=REPO):
    """Repository-relative paths (with /) of the files that go into the zip, sorted."""
    try:
        out = subprocess.run(["git", "-C", repo, "ls-files", "-z", "--"] + TOP_FILES + TOP_FOLDERS,
                             check=True, capture_output=True).stdout.decode("utf-8")
        files = [p for p in out.split("\0") if p and os.path.isfile(os.path.join(repo, p))]
    except (OSError, subprocess.CalledProcessError):
        files = [f for f in TOP_FILES if os.path.isfile(os.path.join(repo, f))]
        for top in TOP_FOLDERS:
            for root, dirs, names in os.walk(os.path.join(repo, top)):
                dirs[:] = sorted(d for d in dirs if d not in EXCLUDED_PARTS)
                files += [os.path.relpath(os.path.join(root, n), repo).replace(os.sep, "/") for n in names]
    return sorted(p for p in files if _wanted(p))


def build_zip(out_dir, repo=REPO):
    """Write the zip; returns its path."""
    version = plugin_version(repo)
    os.makedirs(out_dir, exist_ok=True)
    target = os.path.join(out_dir, f"{PACKAGE}-{version}.zip")
    files = package_files(repo)
    missing = [f for f in TOP_FILES if f not in files]
    if missing:
        raise SystemExit(f"package: {', '.join(missing)} missing from {repo}")
    with atomic_path(target) as tmp:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as zf:
            for rel in files:
                zf.write(os.path.join(repo, rel), f"{PACKAGE}/{rel}")
        size = os.path.getsize(tmp)
        if size > MAX_BYTES:
            raise SystemExit(f"package: {size / 1e6:.1f} MB is above the plugin repository's "
                             f"{MAX_BYTES / 1e6:.0f} MB limit")
    return target, len(files)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(REPO, "build"), help="output folder (default build/)")
    ap.add_argument("--repo", default=REPO, help="plugin repository (default: this checkout)")
    args = ap.parse_args(argv)
    path, n = build_zip(args.out, os.path.abspath(args.repo))
    print(f"package: {path} ({n} files, {os.path.getsize(path) / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
