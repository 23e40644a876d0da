"""Shared fixtures. pytest-qgis (2.1.0) starts one QgsApplication for the session
(fixtures ``qgis_app``, ``qgis_processing``, ``qgis_iface``, ``qgis_new_project``).

The package under test is imported as ``threeline``: ``make test`` puts the folder
holding the ``threeline -> repo`` symlink on PYTHONPATH; when run otherwise this
file creates build/pythonpath/threeline and puts it on sys.path itself.
"""

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import pytest  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
QGIS_PROCESS = os.environ.get("QGIS_PROCESS", "/usr/bin/qgis_process.bin")


def _drop_repo_from_sys_path():
    """The repo root must not be on sys.path: its processing/ package would
    shadow QGIS's `processing` (``python -m pytest`` adds the cwd)."""
    cwd = Path.cwd().resolve()
    for entry in list(sys.path):
        try:
            resolved = Path(entry or ".").resolve()
        except OSError:
            continue
        if resolved == REPO and (entry or cwd == REPO):
            sys.path.remove(entry)
    stale = sys.modules.get("processing")
    if stale is not None and Path(getattr(stale, "__file__", "") or "/").resolve().parent == REPO / "processing":
        del sys.modules["processing"]


def _ensure_threeline_importable():
    spec = importlib.util.find_spec("threeline")
    if spec is not None:
        if Path(spec.origin).resolve().parent != REPO:
            raise RuntimeError("`threeline` resolves to {}, not this checkout {}".format(spec.origin, REPO))
        return
    folder = REPO / "build" / "pythonpath"
    folder.mkdir(parents=True, exist_ok=True)
    link = folder / "threeline"
    if not link.exists():
        link.symlink_to(REPO, target_is_directory=True)
    sys.path.insert(0, str(folder))


_drop_repo_from_sys_path()
_ensure_threeline_importable()


def break_mission(folder):
    """Damage a mission written by write_sample_mission so that validation must
    report errors: the strip file named by mission.json is removed and a
    measurement names an unknown strip. Returns the damaged files."""
    folder = Path(folder)
    strip = folder / "strip01" / "strip.json"
    assert strip.is_file(), "sample mission layout changed: no strip01/strip.json"
    strip.unlink()
    meas = folder / "measurements.csv"
    text = meas.read_text(encoding="utf-8")
    header = next(l for l in text.splitlines() if l and not l.startswith("#")).split(",")
    values = {"id": "ZZ_BROKEN", "strip": "strip99", "channel": "nadir", "line": "10.0",
              "sample": "10.0", "sigma_px": "0.3", "source": "manual"}
    row = ",".join(values.get(name.strip(), "") for name in header)
    meas.write_text(text.rstrip("\n") + "\n" + row + "\n", encoding="utf-8")
    return [strip, meas]


@pytest.fixture(scope="session")
def sample_mission_dir(tmp_path_factory):
    """The core I/O sample mission, written once per session (read-only!)."""
    from threeline.core.io.sample_mission import write_sample_mission

    return Path(write_sample_mission(tmp_path_factory.mktemp("sample") / "mission")).parent


@pytest.fixture()
def good_mission(tmp_path, sample_mission_dir):
    """Path of a fresh copy of the valid sample mission's mission.json."""
    folder = tmp_path / "good"
    shutil.copytree(sample_mission_dir, folder)
    return folder / "mission.json"


@pytest.fixture()
def broken_mission(tmp_path, sample_mission_dir):
    """(mission.json path, damaged files) of a mission that must fail validation."""
    folder = tmp_path / "broken"
    shutil.copytree(sample_mission_dir, folder)
    return folder / "mission.json", break_mission(folder)


_SESSION = {}


@pytest.fixture(scope="session")
def threeline_session_plugin(qgis_processing):
    """A headless ThreeLinePlugin (iface None, as under qgis_process) for the session."""
    from threeline.plugin.threeline_plugin import ThreeLinePlugin

    plugin = ThreeLinePlugin(None)
    plugin.initProcessing()
    _SESSION["plugin"] = plugin
    yield plugin
    _SESSION.pop("plugin", None)
    plugin.unload()


@pytest.fixture()
def threeline_provider(threeline_session_plugin):
    """The registered ``threeline`` provider (for processing.run tests)."""
    from qgis.core import QgsApplication

    threeline_session_plugin.initProcessing()  # idempotent; re-registers after no_threeline_provider
    provider = QgsApplication.processingRegistry().providerById("threeline")
    assert provider is not None and provider is threeline_session_plugin.provider
    return provider


@pytest.fixture()
def no_threeline_provider(qgis_processing):
    """No threeline provider before the test (the session one is unregistered) and
    none left after it."""
    from qgis.core import QgsApplication

    registry = QgsApplication.processingRegistry()
    plugin = _SESSION.get("plugin")
    if plugin is not None:
        plugin.unload()
    assert registry.providerById("threeline") is None, "a threeline provider is registered"
    yield
    leftover = registry.providerById("threeline")
    if leftover is not None:
        registry.removeProvider(leftover)
        pytest.fail("test left a threeline provider registered")


@pytest.fixture(scope="session")
def qgis_process_env(tmp_path_factory):
    """Environment for a qgis_process.bin subprocess: a throwaway profile in which
    the plugin (symlink to this checkout) is enabled."""
    if not os.path.exists(QGIS_PROCESS):
        pytest.skip("{} not installed".format(QGIS_PROCESS))
    config = tmp_path_factory.mktemp("qgis-config")
    plugins = config / "profiles" / "default" / "python" / "plugins"
    plugins.mkdir(parents=True)
    (plugins / "threeline").symlink_to(REPO, target_is_directory=True)
    runtime = config / "xdg-runtime"
    runtime.mkdir(mode=0o700)
    env = dict(os.environ)
    env.update(QT_QPA_PLATFORM="offscreen", QGIS_CUSTOM_CONFIG_PATH=str(config),
               QGIS_PLUGINPATH=str(plugins), XDG_RUNTIME_DIR=str(runtime))
    env["PYTHONPATH"] = os.pathsep.join([str(plugins)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    proc = subprocess.run([QGIS_PROCESS, "plugins", "enable", "threeline"], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout
    return env
