"""Sections of bench/RESULTS.md: one "## <title>" section replaced (or appended) by a bench."""
from __future__ import annotations

import os

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "RESULTS.md")


def write_section(title, text, path=RESULTS):
    """Replace the section ``## title`` of ``path`` by ``text`` (appended when missing)."""
    head = f"## {title}"
    old = open(path, encoding="utf-8").read() if os.path.exists(path) else "# Benchmarks\n"
    if head in old:
        before, rest = old.split(head, 1)
        nxt = rest.find("\n## ")
        old = before.rstrip("\n") + ("\n" + rest[nxt:] if nxt >= 0 else "")
    with open(path, "w", encoding="utf-8") as f:
        f.write(old.rstrip("\n") + f"\n\n{head}\n\n{text.strip()}\n")
    return path
