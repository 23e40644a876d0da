"""Translations: the template i18n/threeline.ts (scripts/update_translations.py) parses and
holds the algorithms' names under their class contexts, and a compiled translation of
the user's locale changes what the toolbox shows until the plugin is unloaded."""

import importlib.util
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytestmark = pytest.mark.qgis

REPO = Path(__file__).resolve().parents[2]
TEMPLATE = REPO / "i18n" / "threeline.ts"

_spec = importlib.util.spec_from_file_location("threeline_update_translations",
                                               REPO / "scripts" / "update_translations.py")
update_translations = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(update_translations)


def _messages(path):
    root = ET.parse(path).getroot()
    assert root.tag == "TS"
    return {(c.findtext("name"), m.findtext("source")) for c in root.iter("context") for m in c.iter("message")}


def test_template_holds_every_algorithm_name_group_and_help(qgis_app):
    from threeline.processing.provider import ALGORITHMS

    have = _messages(TEMPLATE)
    for cls in ALGORITHMS:
        for text in (cls.DISPLAY_NAME, cls.GROUP):
            assert (cls.__name__, text) in have, (cls.__name__, text)
    assert ("ThreeLinePlugin", "ThreeLine tools…") in have
    assert ("ThreeLineAlgorithm", "{}: canceled; no output was written") in have


def test_extractor_reads_tr_calls_class_attributes_and_helpers(tmp_path):
    src = tmp_path / "processing" / "mod.py"
    src.parent.mkdir()
    src.write_text(
        "from qgis.PyQt.QtCore import QCoreApplication\n"
        "def tr(text):\n"
        "    return QCoreApplication.translate('Helper', text)\n"
        "class FooAlgorithm:\n"
        "    DISPLAY_NAME = 'Foo'\n"
        "    HELP = ('a <b> '\n"
        "            'c')\n"
        "    def f(self, x):\n"
        "        return self.tr('Hello {}').format(x) + tr('module level')\n"
        "        + QCoreApplication.translate('Other', 'explicit') + self.tr(x)\n", encoding="utf-8")
    found = {(c, t) for c, t, _ in update_translations.extract_file(str(src))}
    assert found == {("FooAlgorithm", "Foo"), ("FooAlgorithm", "a <b> c"), ("FooAlgorithm", "Hello {}"),
                     ("Helper", "module level"), ("Other", "explicit")}
    out = tmp_path / "i18n" / "t.ts"
    update_translations.write_template(str(out), repo=str(tmp_path), use_pylupdate=False)
    assert ("FooAlgorithm", "a <b> c") in _messages(out)


@pytest.mark.skipif(shutil.which("lrelease") is None, reason="lrelease (Qt Linguist tools) not installed")
def test_a_compiled_translation_is_loaded_and_removed_on_unload(threeline_provider, tmp_path):
    from threeline.plugin.threeline_plugin import ThreeLinePlugin
    from threeline.processing.algorithms.aerotriangulate import AerotriangulateAlgorithm

    tree = ET.parse(TEMPLATE)
    for c in tree.getroot().iter("context"):
        for m in c.iter("message"):
            if (c.findtext("name"), m.findtext("source")) == ("AerotriangulateAlgorithm",
                                                              AerotriangulateAlgorithm.DISPLAY_NAME):
                t = m.find("translation")
                t.text = "Aerotriangulation mit Systemkalibrierung"
                del t.attrib["type"]
    tree.getroot().set("language", "de")
    ts = tmp_path / "threeline_de.ts"
    tree.write(ts, encoding="utf-8", xml_declaration=True)
    subprocess.run(["lrelease", "-silent", str(ts), "-qm", str(tmp_path / "threeline_de.qm")], check=True)

    alg = AerotriangulateAlgorithm()
    plugin = ThreeLinePlugin(None)
    try:
        assert plugin.load_translation("de_DE", str(tmp_path)) == str(tmp_path / "threeline_de.qm")
        assert alg.displayName() == "Aerotriangulation mit Systemkalibrierung"
    finally:
        plugin.unload()
    assert alg.displayName() == AerotriangulateAlgorithm.DISPLAY_NAME
    assert plugin.load_translation("fr", str(tmp_path)) is None
