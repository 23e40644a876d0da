"""Qt6 / QGIS 4 readiness: no PyQt5 import and no unscoped Qt/QGIS enum in the plugin's
Qt-facing code (processing/, plugin/, ui/).

An enum value reached as ``Class.Member`` (``QgsProcessingParameterNumber.Integer``,
``Qt.AlignLeft``) is gone in PyQt6 / QGIS 4; the scoped ``Class.Enum.Member`` works from
QGIS 3.22 on. Each ``Name.Attr`` whose Name was imported from ``qgis.*`` is resolved
against the running bindings, so the scan knows an enum member from a method or class.
"""

import ast
import enum
import importlib
import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.qgis

REPO = Path(__file__).resolve().parents[2]
FOLDERS = ("processing", "plugin", "ui")
FLAG_MEMBER = re.compile(r"^Flag[A-Z]\w*$")


def _is_enum_member(value):
    if isinstance(value, type):
        return False
    if isinstance(value, enum.Enum):
        return True
    # PyQt5 / sip: members are instances of a class whose metatype is sip.enumtype;
    # QFlags values (e.g. Qt.AlignLeft | Qt.AlignTop) likewise
    return type(type(value)).__name__ in ("enumtype", "EnumType", "sipEnumType")


def unscoped_enums(source, filename="<source>"):
    """[(line, "Class.Member"), ...] of unscoped enum accesses, plus PyQt5 imports as
    (line, "import PyQt5...")."""
    tree = ast.parse(source, filename)
    names, found = {}, []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module.split(".")[0] == "PyQt5":
                found.append((node.lineno, "import " + node.module))
            if node.module.split(".")[0] == "qgis":
                try:
                    module = importlib.import_module(node.module)
                except ImportError:
                    continue
                for alias in node.names:
                    if hasattr(module, alias.name):
                        names[alias.asname or alias.name] = getattr(module, alias.name)
        elif isinstance(node, ast.Import):
            found += [(node.lineno, "import " + a.name) for a in node.names if a.name.split(".")[0] == "PyQt5"]
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in names:
            owner = names[node.value.id]
            if isinstance(owner, type) and _is_enum_member(getattr(owner, node.attr, None)):
                found.append((node.lineno, "{}.{}".format(node.value.id, node.attr)))
        elif isinstance(node, ast.Attribute) and FLAG_MEMBER.match(node.attr) \
                and not (isinstance(node.value, ast.Attribute) and node.value.attr in ("Flag", "Flags")):
            # a QGIS flag reached through an instance (definition.FlagOptional, self.FlagHidden)
            found.append((node.lineno, "<instance>.{}".format(node.attr)))
    return sorted(found)


def test_the_scan_finds_unscoped_enums_and_pyqt5(qgis_app):
    bad = ("from qgis.core import QgsProcessingParameterNumber, QgsProcessing\n"
           "from qgis.PyQt.QtCore import Qt\n"
           "from PyQt5.QtCore import QTimer\n"
           "a = QgsProcessingParameterNumber.Integer\n"
           "b = Qt.AlignLeft | Qt.AlignTop\n"
           "c = QgsProcessing.TypeFile\n"
           "d = definition.flags() & definition.FlagOptional\n")
    assert [what for _, what in unscoped_enums(bad)] == [
        "import PyQt5.QtCore", "QgsProcessingParameterNumber.Integer", "Qt.AlignLeft", "Qt.AlignTop",
        "QgsProcessing.TypeFile", "<instance>.FlagOptional"]
    good = ("from qgis.core import QgsProcessingParameterNumber, QgsProcessing\n"
            "from qgis.PyQt.QtCore import Qt\n"
            "a = QgsProcessingParameterNumber.Type.Integer\n"
            "b = Qt.AlignmentFlag.AlignLeft\n"
            "c = QgsProcessing.SourceType.TypeFile\n"
            "d = QgsProcessingParameterNumber.createFromScriptCode\n"
            "e = QgsProcessingParameterDefinition.Flag.FlagOptional\n")
    assert unscoped_enums(good) == []


def test_package_has_no_unscoped_enum_and_no_pyqt5(qgis_app):
    problems = []
    for folder in FOLDERS:
        for path in sorted((REPO / folder).rglob("*.py")):
            for line, what in unscoped_enums(path.read_text(encoding="utf-8"), str(path)):
                problems.append("{}:{}: {}".format(path.relative_to(REPO), line, what))
    assert problems == []


def test_metadata_declares_qt6_support():
    import configparser

    parser = configparser.ConfigParser(interpolation=None)
    parser.read(REPO / "metadata.txt", encoding="utf-8")
    assert parser["general"].get("supportsQt6", "").strip() == "True"
