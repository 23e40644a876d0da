"""Write the translation template i18n/threeline.ts (``make translations``).

The messages are the literals the plugin passes through Qt's translate:
``self.tr("...")`` inside a class (context: the class name, as
``ThreeLineAlgorithm.tr`` translates), ``QCoreApplication.translate("Context", "...")``,
a module's ``tr("...")`` helper (context: the one its ``def tr`` passes to translate),
and the ``DISPLAY_NAME``, ``GROUP`` and ``HELP`` of each algorithm class (translated
with the class name as context by ``processing/algorithms/base.py``). pylupdate5 is
used for the calls when it is installed (the class attributes are added to its
output); otherwise an AST extractor writes the same TS XML. Translators copy the
template to i18n/threeline_<locale>.ts; ``lrelease`` (run here when installed) turns
each into the .qm the plugin loads for that QGIS locale.

Usage: python3 scripts/update_translations.py [--out i18n/threeline.ts]
"""
import argparse
import ast
import glob
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOURCES = ("processing", "plugin", "ui")
CLASS_MESSAGES = ("DISPLAY_NAME", "GROUP", "HELP")


def _literal(node):
    """The str of a constant (concatenated literals are one Constant in the AST)."""
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def _module_tr_context(tree):
    """The context a module-level ``def tr(text)`` passes to translate, or None."""
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name in ("tr", "_tr"):
            for call in ast.walk(node):
                if isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute) \
                        and call.func.attr == "translate" and call.args:
                    return _literal(call.args[0])
    return None


def extract_file(path):
    """[(context, source, line)] of one Python file."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), path)
    module_ctx = _module_tr_context(tree)
    helper_names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name in ("tr", "_tr")}
    found = []

    def visit(node, cls):
        if isinstance(node, ast.ClassDef):
            for stmt in node.body:
                if isinstance(stmt, ast.Assign) and len(stmt.targets) == 1 \
                        and isinstance(stmt.targets[0], ast.Name) and stmt.targets[0].id in CLASS_MESSAGES:
                    text = _literal(stmt.value)
                    if text:
                        found.append((node.name, text, stmt.lineno))
            cls = node.name
        if isinstance(node, ast.Call) and node.args:
            f = node.func
            if isinstance(f, ast.Attribute) and f.attr == "tr" and isinstance(f.value, ast.Name) \
                    and f.value.id == "self" and cls:
                text = _literal(node.args[0])
                if text:
                    found.append((cls, text, node.lineno))
            elif isinstance(f, ast.Attribute) and f.attr == "translate" and len(node.args) >= 2:
                ctx, text = _literal(node.args[0]), _literal(node.args[1])
                if ctx and text:
                    found.append((ctx, text, node.lineno))
            elif isinstance(f, ast.Name) and f.id in helper_names and module_ctx:
                text = _literal(node.args[0])
                if text:
                    found.append((module_ctx, text, node.lineno))
        for child in ast.iter_child_nodes(node):
            visit(child, cls)

    visit(tree, None)
    return found


def source_files(repo=REPO):
    files = []
    for top in SOURCES:
        files += glob.glob(os.path.join(repo, top, "**", "*.py"), recursive=True)
    return sorted(files)


def extract(repo=REPO):
    """{context: {source: [(relative path, line), ...]}} of every source file."""
    messages = {}
    for path in source_files(repo):
        rel = os.path.relpath(path, repo).replace(os.sep, "/")
        for ctx, text, line in extract_file(path):
            messages.setdefault(ctx, {}).setdefault(text, []).append((rel, line))
    return messages


def _add_message(context, text, where):
    m = ET.SubElement(context, "message")
    # the file only, no line (as lupdate -locations none keeps them): the template does
    # not change, nor conflict in a merge, when code moves
    for rel in dict.fromkeys(rel for rel, _ in where):
        ET.SubElement(m, "location", {"filename": "../" + rel})
    ET.SubElement(m, "source").text = text
    ET.SubElement(m, "translation", {"type": "unfinished"})


def _serialize(root):
    ET.indent(root, "    ")
    return ('<?xml version="1.0" encoding="utf-8"?>\n<!DOCTYPE TS>\n'
            + ET.tostring(root, encoding="unicode") + "\n").encode("utf-8")


def ts_xml(messages, language=None):
    """The TS document (Qt Linguist 2.1) of ``messages`` as bytes; locations relative
    to the i18n folder, as lupdate writes them, without line numbers."""
    root = ET.Element("TS", {"version": "2.1"})
    if language:
        root.set("language", language)
    for ctx in sorted(messages):
        c = ET.SubElement(root, "context")
        ET.SubElement(c, "name").text = ctx
        for text, where in sorted(messages[ctx].items(), key=lambda kv: kv[1][0]):
            _add_message(c, text, where)
    return _serialize(root)


def _with_pylupdate(exe, repo, messages):
    """pylupdate5's template, with the class-attribute messages it cannot see added."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "threeline.ts")
        subprocess.run([exe, "-noobsolete", *source_files(repo), "-ts", out], check=True, capture_output=True)
        tree = ET.parse(out)
    have = {(c.findtext("name"), m.findtext("source")) for c in tree.getroot().iter("context")
            for m in c.iter("message")}
    for ctx, texts in messages.items():
        for text, where in texts.items():
            if (ctx, text) in have:
                continue
            c = next((c for c in tree.getroot().iter("context") if c.findtext("name") == ctx), None)
            if c is None:
                c = ET.SubElement(tree.getroot(), "context")
                ET.SubElement(c, "name").text = ctx
            _add_message(c, text, where)
    return _serialize(tree.getroot())


def write_template(out, repo=REPO, use_pylupdate=True):
    messages = extract(repo)
    exe = shutil.which("pylupdate5") if use_pylupdate else None
    data = _with_pylupdate(exe, repo, messages) if exe else ts_xml(messages)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    tmp = out + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, out)
    return out, sum(len(v) for v in messages.values()), "pylupdate5" if exe else "AST extractor"


def release(folder):
    """lrelease every i18n/threeline_<locale>.ts into its .qm (when lrelease is installed)."""
    exe = shutil.which("lrelease")
    done = []
    for ts in sorted(glob.glob(os.path.join(folder, "threeline_*.ts"))):
        if exe:
            subprocess.run([exe, "-silent", ts, "-qm", ts[:-3] + ".qm"], check=True)
            done.append(ts[:-3] + ".qm")
    return done


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(REPO, "i18n", "threeline.ts"))
    ap.add_argument("--no-pylupdate", action="store_true", help="always use the AST extractor")
    args = ap.parse_args(argv)
    out, n, how = write_template(args.out, use_pylupdate=not args.no_pylupdate)
    print(f"translations: {out} ({n} messages, {how})")
    for qm in release(os.path.dirname(out)):
        print(f"translations: {qm}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
