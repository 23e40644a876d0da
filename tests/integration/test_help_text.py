"""Every algorithm's help renders in the Processing dialog (HTML) without losing text."""

import re

import pytest
from qgis.PyQt.QtGui import QTextDocument

pytestmark = pytest.mark.qgis


def _words(text):
    return re.sub(r"\s+", " ", text).strip()


def _rendered(html_text):
    doc = QTextDocument()
    doc.setHtml(html_text)
    return doc.toPlainText()


def test_help_html_keeps_markup_like_text(qgis_app):
    from threeline.processing.algorithms.base import help_html

    plain = 'Writes OUTPUT_FOLDER/<strip>/trajectory.csv & a <b>report</b>; "a < b"\nnext line\n\nsecond'
    html_text = help_html(plain)
    assert _rendered(html_text).split("\n") == ['Writes OUTPUT_FOLDER/<strip>/trajectory.csv & a <b>report</b>; '
                                                '"a < b"', "next line", "second"]
    # without escaping the tag-like words are lost: the check below can fail
    assert "<strip>" not in _rendered(plain.replace("\n", "<br>"))


def test_every_algorithm_help_renders_without_loss(threeline_provider):
    from threeline.processing.algorithms.base import ThreeLineAlgorithm
    algorithms = [a for a in threeline_provider.algorithms() if isinstance(a, ThreeLineAlgorithm)]   # not models
    assert len(algorithms) >= 5
    for alg in algorithms:
        plain = type(alg).HELP
        assert len(plain) > 100, alg.id()
        rendered = _rendered(alg.shortHelpString())
        assert _words(rendered) == _words(plain), alg.id()
        for token in re.findall(r"<[^<>\s]+>", plain):
            assert token in rendered, (alg.id(), token)
        # paragraphs and line breaks of the plain text survive as lines
        lines = [line.strip() for line in plain.split("\n") if line.strip()]
        assert [line.strip() for line in rendered.split("\n")] == lines, alg.id()
