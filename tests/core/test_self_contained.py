"""The plugin is self-contained: the shipped data are found relative to the package,
and no code, test, script or build file names a folder of one particular machine."""
import os
import re
from pathlib import Path

from osgeo import gdal

from threeline.core.simulation.presets import DATA_DIR, DEFAULT_DEM, DEFAULT_TEXTURES, resolve_options

REPO = Path(__file__).resolve().parents[2]
# folders and files that make up the plugin, its tests and its build
SCANNED = ["__init__.py", "metadata.txt", "Makefile", "README.md", "pytest.ini", "requirements.txt",
           "ruff.toml", ".ci", "core", "plugin", "processing", "ui", "tests", "scripts", "docs", "data"]
SUFFIXES = {".py", ".md", ".txt", ".toml", ".ini", ".cfg", ".json", ".sh", ".html", ""}
# a user's home, this machine's work folders, the sibling folder of the data's origin;
# system paths such as /usr/bin/qgis_process.bin are allowed
FORBIDDEN = re.compile(r"(?<![\w.])(/" + "work/|/" + "home/|/" + "Users/|/" + "root/|[A-Za-z]:\\\\Users)"
                       r"|\.\./" + "shared\\b|\"\\.\\.\",\\s*\"" + "shared\"")


def _text_files():
    for name in SCANNED:
        path = REPO / name
        if path.is_file():
            yield path
        elif path.is_dir():
            for root, dirs, files in os.walk(path):
                dirs[:] = [d for d in dirs if d not in ("__pycache__", ".pytest_cache")]
                for f in files:
                    p = Path(root) / f
                    if p.suffix in SUFFIXES or f == "run":
                        yield p


def test_no_absolute_paths_in_code_tests_scripts_or_makefile():
    scanned, hits = 0, []
    for path in _text_files():
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        scanned += 1
        for k, line in enumerate(text.splitlines(), 1):
            if FORBIDDEN.search(line):
                hits.append(f"{path.relative_to(REPO)}:{k}: {line.strip()}")
    assert scanned > 100, f"only {scanned} files scanned: the scan misses the repository"
    assert not hits, "machine-specific absolute paths:\n" + "\n".join(hits)


def test_the_pattern_catches_what_it_must():
    """The scan above is only as good as its pattern: it must flag these and pass those."""
    bad = ['DATA_DIR = "/' + 'work/shared/data"', "open('/" + "home/user/dem.tif')",
           'os.path.join(here, "..", "..", "' + 'shared", "data")',
           "p = '../" + "shared/data/dem'"]
    good = ['QGIS_PROCESS = "/usr/bin/qgis_process.bin"', "see docs/formats.md, section 5",
            "x = a/workload", "shared_dem = 1"]
    assert all(FORBIDDEN.search(s) for s in bad), [s for s in bad if not FORBIDDEN.search(s)]
    assert not any(FORBIDDEN.search(s) for s in good), [s for s in good if FORBIDDEN.search(s)]


def test_shipped_data_inside_the_package():
    data = Path(DATA_DIR).resolve()
    assert data == (REPO / "data").resolve()
    assert (data / "README.md").is_file() and (data / "texture" / "LICENSE-seneca-CC0.txt").is_file()
    dem = gdal.Open(DEFAULT_DEM)
    assert (dem.RasterXSize, dem.RasterYSize) == (1197, 643)       # as shipped, not resampled
    assert len(DEFAULT_TEXTURES) == 3
    for p in DEFAULT_TEXTURES:
        ds = gdal.Open(p)
        assert (ds.RasterXSize, ds.RasterYSize) == (3600, 2700), p
    cfg = resolve_options("mini")
    assert cfg["dem_path"] == DEFAULT_DEM and cfg["texture_paths"] == DEFAULT_TEXTURES
