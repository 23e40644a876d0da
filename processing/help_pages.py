"""The help page of an algorithm (docs/help/<name>.html, the target of ``helpUrl()``).

One page per algorithm, written by scripts/help_pages.py from what the dialog shows:
the algorithm's help text (the same HTML as ``shortHelpString()``), then its
parameters as the dialog lists them (label, command-line name, default; the advanced
ones marked as such) and its outputs. tests/integration/test_dialogs.py checks that
the shipped pages are the ones this module writes.
"""

import html

from qgis.core import QgsProcessingParameterEnum

from .compat import FLAG_ADVANCED, FLAG_OPTIONAL

STYLE = ("body{font-family:sans-serif;max-width:52em;margin:1em auto;line-height:1.4}"
         "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;text-align:left;"
         "vertical-align:top}code{background:#f3f3f3}")


def _default(definition):
    value = definition.defaultValue()
    if isinstance(definition, QgsProcessingParameterEnum) and isinstance(value, int) and not isinstance(value, bool):
        options = definition.options()
        value = options[value] if 0 <= value < len(options) else value
    if value is None or value == "":
        return ""
    return str(value)


def _parameter_rows(alg):
    rows = []
    for d in alg.parameterDefinitions():
        kind = "advanced" if d.flags() & FLAG_ADVANCED else ("optional" if d.flags() & FLAG_OPTIONAL else "")
        options = ", ".join(d.options()) if isinstance(d, QgsProcessingParameterEnum) else ""
        rows.append("<tr><td>{}</td><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td></tr>".format(
            html.escape(d.description()), html.escape(d.name()), html.escape(_default(d)), html.escape(options),
            kind))
    return rows


def help_page_html(alg):
    """The HTML page of ``alg`` (an initialized ThreeLineAlgorithm)."""
    title = html.escape(alg.displayName())
    outputs = "".join("<tr><td>{}</td><td><code>{}</code></td></tr>".format(
        html.escape(o.description()), html.escape(o.name())) for o in alg.outputDefinitions())
    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        "<title>ThreeLine: {}</title>".format(title),
        "<style>{}</style></head><body>".format(STYLE),
        "<h1>{}</h1>".format(title),
        "<p>Processing toolbox: ThreeLine &gt; {} &gt; {} (<code>{}</code> in qgis_process and "
        "processing.run).</p>".format(html.escape(alg.group()), title, html.escape("threeline:" + alg.name())),
        alg.shortHelpString(),
        "<h2>Parameters</h2>",
        "<p>In the order of the dialog; the advanced ones are folded under "
        "<em>Advanced Parameters</em>.</p>",
        "<table><tr><th>Label</th><th>Name</th><th>Default</th><th>Options</th><th></th></tr>",
        *_parameter_rows(alg),
        "</table>",
        "<h2>Outputs</h2>",
        "<table><tr><th>Output</th><th>Name</th></tr>{}</table>".format(outputs),
        '<p>File formats, frames and conventions: <a href="../formats.md">docs/formats.md</a>.</p>',
        "</body></html>",
        "",
    ])
