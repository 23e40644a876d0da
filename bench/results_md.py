"""One writer of bench/RESULTS.md sections (each benchmark owns one ``## `` section)."""
import os
import re

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "RESULTS.md")


def write_section(section, text, path=RESULTS):
    """Replace the section headed ``section`` (the whole heading line, up to the next
    ``## ``) by ``text``, or append it; returns the path. A heading that only begins
    with ``section`` ("## Ortho on Dask" for "## Ortho") is another section."""
    old = open(path, encoding="utf-8").read() if os.path.exists(path) else "# Benchmarks\n"
    m = re.search("^" + re.escape(section.strip()) + "[ \t]*$", old, re.M)
    if m:
        head, rest = old[:m.start()], old[m.end():]
        nxt = rest.find("\n## ")
        old = head.rstrip("\n") + ("\n" + rest[nxt:] if nxt >= 0 else "")
    with open(path, "w", encoding="utf-8") as f:
        f.write(old.rstrip("\n") + "\n\n" + text)
    return path
