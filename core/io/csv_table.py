"""Strict CSV tables (docs/formats.md, section 5): UTF-8, a header row, ``#`` comment lines,
extra columns allowed and ignored.

Every error names the file, the 1-based *physical* line (header, comment and blank
lines counted) and the column of the first bad value. Quoted fields spanning lines are
not supported (no documented file needs them).
"""
from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field

import numpy as np

from .atomic import atomic_write_text
from .errors import MissionFileError


@dataclass
class CsvTable:
    """Columns of a CSV file.

    ``columns`` maps column name -> numpy array (float64 for numeric columns, object
    array of str for text columns); only required columns and the optional columns
    present in the file (or given a default) are there. ``lines`` holds the physical
    line number (1-based) of every data row, ``header_line`` that of the header.
    ``header`` is the full header (extra columns included).
    """

    path: str
    header: list
    header_line: int
    lines: np.ndarray
    columns: dict = field(default_factory=dict)
    present: set = field(default_factory=set)

    def __len__(self):
        return int(self.lines.size)

    def __contains__(self, name):
        return name in self.columns

    def __getitem__(self, name):
        return self.columns[name]

    def has_column(self, name) -> bool:
        """True when the column is in the file's header."""
        return name in self.header

    def error(self, row, column, message) -> MissionFileError:
        """A MissionFileError at data row ``row`` (0-based; None = header)."""
        line = self.header_line if row is None else int(self.lines[row])
        return MissionFileError(self.path, message, line=line, column=column)


def _read_lines(path):
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise MissionFileError(path, "file not found") from None
    except IsADirectoryError:
        raise MissionFileError(path, "is a folder, not a file") from None
    except OSError as exc:
        raise MissionFileError(path, f"cannot read: {exc.strerror or exc}") from None
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = None                         # find the line below
    if text is not None:
        out = text.split("\n")
        if out and out[-1] == "":
            out.pop()
        return [ln.rstrip("\r") for ln in out]
    lines = raw.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    out = []
    for i, b in enumerate(lines):
        try:
            out.append(b.decode("utf-8").rstrip("\r"))
        except UnicodeDecodeError as exc:
            raise MissionFileError(path, f"not UTF-8 text (byte {exc.start + 1} of the line)",
                                   line=i + 1) from None
    return out


def _split(text):
    if '"' not in text and "\0" not in text:
        # no quoting: what csv.reader returns, an order of magnitude faster (imu.csv)
        return [c.strip() for c in text.split(",")]
    return [c.strip() for c in next(csv.reader([text], skipinitialspace=True))]


def _columns_unquoted(rows, ncol):
    """The cells of ``rows`` by column (stripped), when no row is quoted and every row
    has exactly ``ncol`` fields: what the row-by-row parser gives, in a few C-level
    passes (an imu.csv has 10^5 rows and more). None otherwise: the row-by-row parser
    then also names the first bad row."""
    text = "\n".join(rows)
    if '"' in text or "\0" in text or any(c != ncol - 1 for c in map(str.count, rows, [","] * len(rows))):
        return None
    flat = text.replace("\n", ",").split(",") if rows else []
    if " " in text or "\t" in text:
        flat = [c.strip() for c in flat]
    return [flat[k::ncol] for k in range(ncol)]


def _parse_float(path, name, values, lines):
    """float64 array of cells, errors at the first bad cell (index, MissionFileError)."""
    try:
        arr = np.fromiter(map(float, values), float, len(values))
        bad = ~np.isfinite(arr)
        if not bad.any():
            return arr, None
        i = int(np.argmax(bad))
    except ValueError:
        i = None
        for k, v in enumerate(values):
            try:
                float(v)
            except ValueError:
                i = k
                break
        if i is None:                                   # pragma: no cover - defensive
            raise
    v = values[i]
    if v == "":
        msg = "empty value"
    else:
        try:
            f = float(v)
            msg = f"value '{v}' is not a finite number" if not np.isfinite(f) else f"bad value '{v}'"
        except ValueError:
            msg = f"value '{v}' is not a number"
    return None, (i, MissionFileError(path, msg, line=int(lines[i]), column=name))


def _header_hint(header, missing):
    """Why a header lacks the columns, when it is a common export habit: another
    separator (a spreadsheet's ';' or a tab: the format is comma-separated with '.'
    decimals) or the names in another case (names are lower case)."""
    if len(header) == 1:
        for sep, name in ((";", "';'"), ("\t", "tabs"), ("|", "'|'")):
            if sep in header[0]:
                return (f". The columns are separated by {name}: the format is comma-separated, "
                        "with '.' as the decimal point")
    lower = {h.strip().lower(): h for h in header}
    renamed = [f"{lower[c]} -> {c}" for c in missing if c in lower and lower[c] != c]
    if renamed:
        return ". Column names are lower case (" + ", ".join(renamed) + ")"
    return ""


def read_csv(path, required=(), optional=(), text=(), defaults=None, min_rows=1) -> CsvTable:
    """Read a documented CSV strictly.

    ``required`` / ``optional``: column names; ``text``: those of them that are strings
    (all others are parsed as finite float64). ``defaults``: optional column -> value
    used for empty cells and for the whole column when the column is absent; an empty
    cell of a column without a default is an error. ``min_rows``: fewest data rows.

    Errors (MissionFileError): missing file, not UTF-8, no header, duplicate header
    names, missing required columns, a row with a wrong number of fields, empty cells,
    values that are not numbers, NaN or infinite values. The first bad value in file
    order is reported.
    """
    path = os.fspath(path)
    defaults = dict(defaults or {})
    raw = _read_lines(path)
    header, header_line, rows, lines = None, None, [], []
    for i, s in enumerate(raw):
        st = s.strip()
        if not st or st.startswith("#"):
            continue
        if header is None:
            header, header_line = _split(s), i + 1
            continue
        rows.append(s)
        lines.append(i + 1)
    if header is None:
        raise MissionFileError(path, "no header row (file is empty or only comments)",
                               line=len(raw) if raw else None)
    seen = set()
    for h in header:
        if h == "":
            raise MissionFileError(path, "empty column name in the header", line=header_line)
        if h in seen:
            raise MissionFileError(path, f"duplicate column name '{h}' in the header",
                                   line=header_line, column=h)
        seen.add(h)
    missing = [c for c in required if c not in seen]
    if missing:
        raise MissionFileError(path, "missing required column(s): " + ", ".join(missing)
                               + f" (header: {','.join(header)})" + _header_hint(header, missing),
                               line=header_line)
    lines = np.asarray(lines, dtype=np.int64)
    ncol = len(header)
    by_column = _columns_unquoted(rows, ncol)
    if by_column is None:
        cells = []
        for s, ln in zip(rows, lines):
            f = _split(s)
            if len(f) > ncol and all(c == "" for c in f[ncol:]):
                f = f[:ncol]                                # trailing separators
            if len(f) != ncol:
                raise MissionFileError(path, f"{len(f)} fields, the header has {ncol}", line=int(ln))
            cells.append(f)
        by_column = [[r[k] for r in cells] for k in range(ncol)]
    n_rows = len(rows)
    if n_rows < min_rows:
        raise MissionFileError(path, f"{n_rows} data row(s), at least {min_rows} needed",
                               line=len(raw))
    index = {h: k for k, h in enumerate(header)}
    wanted = list(required) + [c for c in optional if c not in required]
    text = set(text)
    cols, present, first_err = {}, set(), None
    for name in wanted:
        if name not in index:
            if name in defaults:
                n = n_rows
                cols[name] = (np.array([defaults[name]] * n, dtype=object) if name in text
                              else np.full(n, float(defaults[name])))
            continue
        present.add(name)
        k = index[name]
        vals = by_column[k]
        if name in defaults:
            d = defaults[name] if name in text else repr(float(defaults[name]))
            vals = [d if v == "" else v for v in vals]
        if name in text:
            empty = [i for i, v in enumerate(vals) if v == ""]
            if empty:
                err = (empty[0], MissionFileError(path, "empty value", line=int(lines[empty[0]]),
                                                  column=name))
            else:
                err = None
                cols[name] = np.array(vals, dtype=object)
        else:
            arr, err = _parse_float(path, name, vals, lines)
            if err is None:
                cols[name] = arr
        if err is not None and (first_err is None or (err[0], k) < first_err[:2]):
            first_err = (err[0], k, err[1])
    if first_err is not None:
        raise first_err[2]
    return CsvTable(path, header, header_line, lines, cols, present)


def format_float(v) -> str:
    """Shortest text that reads back to the same float64."""
    return repr(float(v))


def write_csv(path, header, columns, formats=None):
    """Write a CSV atomically: the header in the first line, then the rows; no comment
    lines (QGIS's delimited-text provider reads a ``#`` line as the header or a row,
    docs/formats.md, section 5), so every file written opens as a layer with its defaults.

    ``columns``: sequence of 1-D sequences (one per header name). Floats are written
    with round-trip precision unless ``formats`` maps a column name to a format spec
    (e.g. ``".3f"``); strings are written as given (quoted when they hold a comma).
    """
    formats = formats or {}
    n = len(columns[0]) if columns else 0
    cols_txt = []
    for name, col in zip(header, columns):
        if len(col) != n:
            raise ValueError(f"column {name} has {len(col)} values, expected {n}")
        fmt = formats.get(name)
        arr = np.asarray(col)
        if arr.dtype.kind in "fc":
            if fmt:
                cols_txt.append([format(float(v), fmt) for v in arr])
            else:
                cols_txt.append([repr(float(v)) for v in arr.tolist()])
        elif arr.dtype.kind in "iub":
            cols_txt.append([str(int(v)) for v in arr.tolist()])
        else:
            out = []
            for v in col:
                if isinstance(v, float):
                    out.append(format(v, fmt) if fmt else repr(v))
                else:
                    s = str(v)
                    out.append('"' + s.replace('"', '""') + '"' if ("," in s or '"' in s) else s)
            cols_txt.append(out)
    parts = [",".join(header) + "\n"]
    for row in zip(*cols_txt):
        parts.append(",".join(row) + "\n")
    atomic_write_text(path, "".join(parts))


def read_header(path):
    """(header names, physical line) of a CSV file without reading its rows."""
    path = os.fspath(path)
    for i, s in enumerate(_read_lines(path)):
        st = s.strip()
        if st and not st.startswith("#"):
            return _split(s), i + 1
    raise MissionFileError(path, "no header row (file is empty or only comments)")
