"""The plugin zip (``make package``): the plugin repository's checks on metadata.txt and
on the archive, and an install into a fresh QGIS profile that runs algorithms from it."""

import configparser
import importlib.util
import io
import json
import os
import re
import subprocess
import zipfile
from pathlib import Path
from urllib.parse import urlparse

import pytest

REPO = Path(__file__).resolve().parents[2]
QGIS_PROCESS = os.environ.get("QGIS_PROCESS", "/usr/bin/qgis_process.bin")
REQUIRED = ("name", "description", "version", "qgisMinimumVersion", "author", "email", "about", "tracker",
            "repository")

_spec = importlib.util.spec_from_file_location("threeline_package_script", REPO / "scripts" / "package.py")
package_script = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(package_script)


def _metadata(text):
    parser = configparser.ConfigParser(interpolation=None)
    parser.optionxform = str
    parser.read_file(io.StringIO(text))
    assert parser.has_section("general"), "metadata.txt has no [general] section"
    return dict(parser["general"])


def metadata_problems(meta, names):
    """What the QGIS plugin repository (and its publishing guidelines) would refuse in
    a plugin whose metadata is ``meta`` and whose archive holds ``names``."""
    problems = [f"{k}: missing or empty" for k in REQUIRED if not meta.get(k, "").strip()]
    if not re.fullmatch(r"\d+\.\d+\.\d+", meta.get("version", "")):
        problems.append(f"version {meta.get('version')!r} is not MAJOR.MINOR.PATCH")
    for k in ("qgisMinimumVersion", "qgisMaximumVersion"):
        if not re.fullmatch(r"\d+\.\d+", meta.get(k, "")):
            problems.append(f"{k} {meta.get(k)!r} is not MAJOR.MINOR")
    if len(meta.get("about", "")) < 200:
        problems.append("about is shorter than 200 characters")
    if "/" in meta.get("author", ""):
        problems.append("author contains a slash")
    if not re.fullmatch(r"[^@\s]+@[^@\s]+\.[a-z]{2,}", meta.get("email", "")):
        problems.append(f"email {meta.get('email')!r} is not an address")
    for k in ("homepage", "tracker", "repository"):
        url = urlparse(meta.get(k, ""))
        if url.scheme != "https" or not url.netloc:
            problems.append(f"{k}: not an https URL")
    tags = [t.strip() for t in meta.get("tags", "").split(",") if t.strip()]
    if len(tags) < 3:
        problems.append("fewer than 3 tags")
    for k in ("experimental", "deprecated", "server"):
        if meta.get(k, "False").strip().lower() not in ("true", "false"):
            problems.append(f"{k} must be True or False")
    if meta.get("hasProcessingProvider", "").strip().lower() != "yes":
        problems.append("hasProcessingProvider is not yes")
    first = (meta.get("changelog", "").strip().splitlines() or [""])[0].strip()
    if first != meta.get("version"):
        problems.append(f"the changelog starts with {first!r}, not the version {meta.get('version')}")
    for k, v in meta.items():
        if re.search(r"(^|[\s=\"'])(/(?!/)|[A-Za-z]:\\)", v) or "../" in v:
            problems.append(f"{k}: holds an absolute or parent path")
    top = {n.split("/")[0] for n in names}
    if len(top) != 1:
        problems.append(f"the archive has {len(top)} top folders")
    pkg = next(iter(top)) if top else ""
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]+", pkg):
        problems.append(f"top folder {pkg!r} is not a valid package name")
    for need in ("__init__.py", "metadata.txt", "LICENSE", meta.get("icon", "icon?")):
        if f"{pkg}/{need}" not in names:
            problems.append(f"{pkg}/{need} missing from the archive")
    for n in names:
        parts = n.split("/")
        if n.startswith("/") or ".." in parts or n.endswith((".pyc", ".pyo")) or \
                {"__pycache__", ".git", "__MACOSX"} & set(parts):
            problems.append(f"forbidden entry {n}")
    return problems


def test_metadata_checker_finds_problems():
    """The checker below is only as good as what it rejects."""
    meta = _metadata((REPO / "metadata.txt").read_text(encoding="utf-8"))
    names = [f"threeline/{n}" for n in ("__init__.py", "metadata.txt", "LICENSE", meta["icon"])]
    assert metadata_problems(meta, names) == []
    bad = dict(meta, version="0.2", about="short", email="", homepage="/var/www/site",
               changelog="\n0.1.0\n- old")
    found = metadata_problems(bad, names[:2] + ["threeline/core/__pycache__/x.pyc", "other/a.py"])
    for text in ("email: missing", "version '0.2'", "about is shorter", "homepage: not an https URL",
                 "homepage: holds an absolute", "changelog starts", "2 top folders", "LICENSE missing",
                 "forbidden entry threeline/core/__pycache__/x.pyc"):
        assert any(text in p for p in found), (text, found)


@pytest.fixture(scope="module")
def plugin_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("package")
    path, n_files = package_script.build_zip(str(out), str(REPO))
    return Path(path), n_files


def test_zip_contents_pass_the_repository_checks(plugin_zip):
    path, n_files = plugin_zip
    meta = _metadata((REPO / "metadata.txt").read_text(encoding="utf-8"))
    assert path.name == "threeline-{}.zip".format(meta["version"])
    with zipfile.ZipFile(path) as zf:
        assert zf.testzip() is None
        names = zf.namelist()
        packed_meta = _metadata(zf.read("threeline/metadata.txt").decode("utf-8"))
    assert len(names) == n_files > 50
    assert packed_meta == meta
    assert metadata_problems(meta, names) == []
    assert path.stat().st_size < package_script.MAX_BYTES
    tops = {n.split("/")[1] for n in names}
    assert tops == {"metadata.txt", "__init__.py", "LICENSE", "README.md", "core", "plugin", "processing", "ui",
                    "icons", "data", "docs", "i18n", "styles", "models"}
    for shipped in ("data/dem/bigtujunga.tif", "data/texture/LICENSE-seneca-CC0.txt", "data/README.md",
                    "docs/formats.md", "processing/provider.py", "core/simulation/presets.py",
                    "docs/help/aerotriangulate.html", "icons/alg_aerotriangulate.svg", "i18n/threeline.ts",
                    "styles/residuals.qml", "styles/dtm.qml", "models/threeline_chain.model3"):
        assert "threeline/" + shipped in names, shipped
    assert not [n for n in names if n.split("/")[1] in ("tests", "bench", "scripts", "build", ".venv", ".ci")]


def _venv_site_packages():
    """The folder that gives qgis_process the pip extras (opencv), nothing of the repo."""
    spec = importlib.util.find_spec("cv2")
    assert spec is not None and spec.origin, "opencv (cv2) is not importable in the test environment"
    site = Path(spec.origin).resolve().parents[1]
    # the venv may live inside the checkout (.venv); what matters is that the folder
    # holds no copy of the plugin: neither the checkout nor its parent
    assert site not in (REPO, REPO.parent) and not (site / "threeline").exists()
    return str(site)


@pytest.mark.qgis
@pytest.mark.slow            # about 70 s on the shared 2-core machine (runs in `make test`)
def test_zip_installs_and_runs_in_a_fresh_profile(plugin_zip, tmp_path):
    """Unpacked into an empty profile, enabled with ``qgis_process plugins enable``, the
    installed copy simulates a mission from its own shipped data and validates it."""
    if not os.path.exists(QGIS_PROCESS):
        pytest.fail("{} not installed".format(QGIS_PROCESS))
    path, _ = plugin_zip
    config = tmp_path / "qgis-config"
    plugins = config / "profiles" / "default" / "python" / "plugins"
    plugins.mkdir(parents=True)
    with zipfile.ZipFile(path) as zf:
        zf.extractall(plugins)
    installed = plugins / "threeline"
    assert (installed / "metadata.txt").is_file() and not (installed / "tests").exists()
    runtime = tmp_path / "xdg-runtime"
    runtime.mkdir(mode=0o700)
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "QGIS_PLUGINPATH", "QGIS_CUSTOM_CONFIG_PATH", "THREELINE_QGIS_CONFIG")}
    env.update(QT_QPA_PLATFORM="offscreen", QGIS_CUSTOM_CONFIG_PATH=str(config), XDG_RUNTIME_DIR=str(runtime),
               PYTHONPATH=_venv_site_packages())

    def run(*args):
        proc = subprocess.run([QGIS_PROCESS, *args], env=env, cwd=str(tmp_path), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, timeout=300)
        assert proc.returncode == 0, "qgis_process {}:\n{}\n{}".format(" ".join(args), proc.stdout, proc.stderr)
        return proc

    run("plugins", "enable", "threeline")
    out = tmp_path / "sim"
    proc = run("--json", "run", "threeline:simulatemission", "--", "PRESET=mini", "SEED=3", "STRIP_LENGTH=2700",
               "N_POINTS=25", "N_CONTROL=4", "RENDER_IMAGES=false", "OUTPUT_FOLDER={}".format(out))
    result = json.loads(proc.stdout)["results"]
    assert result["MISSION"] == str(out / "mission.json") and result["N_POINTS_OUT"] > 10
    sim = json.loads((out / "simulation.json").read_text(encoding="utf-8"))
    # the installed copy ran, on the data it ships
    assert Path(sim["terrain"]["dem"]).resolve() == (installed / "data" / "dem" / "bigtujunga.tif").resolve()
    assert all(Path(p).resolve().parent == (installed / "data" / "texture").resolve()
               for p in sim["radiance"]["texture"]["photos"])
    report = tmp_path / "report.json"
    proc = run("--json", "run", "threeline:validatemission", "--", "MISSION={}".format(out),
               "OUTPUT={}".format(report))
    assert json.loads(proc.stdout)["results"]["OK"] is True
    assert json.loads(report.read_text(encoding="utf-8"))["ok"] is True
