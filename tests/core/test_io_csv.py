"""Strict CSV reading/writing and atomic writes (core/io/csv_table.py, atomic.py)."""
import os

from pathlib import Path

import numpy as np
import pytest

from threeline.core.io.atomic import atomic_path, atomic_write_text
from threeline.core.io.csv_table import read_csv, write_csv
from threeline.core.io.errors import MissionFileError


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return str(p)


GPS = ("# GPS antenna positions\n"       # line 1
       "# second comment\n"             # line 2
       "time,lat,lon,h,extra\n"         # line 3 header
       "1.0,34.3,-118.2,3000,a\n"       # line 4
       "\n"                             # line 5 blank
       "# a comment between rows\n"     # line 6
       "2.0,34.3001,-118.2,3000,b\n")   # line 7


def test_reads_columns_and_physical_lines(tmp_path):
    p = write(tmp_path, "gps.csv", GPS)
    t = read_csv(p, required=("time", "lat", "lon", "h"))
    assert t.header_line == 3
    assert list(t.lines) == [4, 7]
    np.testing.assert_array_equal(t["lat"], [34.3, 34.3001])
    assert "extra" not in t.columns          # extra columns ignored
    assert t.has_column("extra")


@pytest.mark.parametrize("bad,message", [
    ("abc", "value 'abc' is not a number"),
    ("nan", "value 'nan' is not a finite number"),
    ("inf", "value 'inf' is not a finite number"),
    ("", "empty value"),
])
def test_bad_value_names_file_line_column(tmp_path, bad, message):
    p = write(tmp_path, "gps.csv", GPS.replace("2.0,34.3001", f"2.0,{bad}"))
    with pytest.raises(MissionFileError) as e:
        read_csv(p, required=("time", "lat", "lon", "h"))
    assert e.value.line == 7 and e.value.column == "lat"
    assert str(e.value) == f"gps.csv, line 7, column 'lat': {message}"


def test_first_bad_value_in_file_order(tmp_path):
    text = "time,lat\n1,x\n2,3\ny,4\n"
    p = write(tmp_path, "a.csv", text)
    with pytest.raises(MissionFileError) as e:
        read_csv(p, required=("time", "lat"))
    assert (e.value.line, e.value.column) == (2, "lat")


def test_wrong_field_count(tmp_path):
    p = write(tmp_path, "gps.csv", GPS.replace("2.0,34.3001,-118.2,3000,b", "2.0,34.3,-118.2"))
    with pytest.raises(MissionFileError) as e:
        read_csv(p, required=("time", "lat", "lon", "h"))
    assert e.value.line == 7 and "3 fields, the header has 5" in str(e.value)


def test_missing_required_column(tmp_path):
    p = write(tmp_path, "gps.csv", GPS)
    with pytest.raises(MissionFileError) as e:
        read_csv(p, required=("time", "lat", "lon", "h", "sigma_n"))
    assert e.value.line == 3 and "sigma_n" in str(e.value)


def test_missing_file_and_empty_file(tmp_path):
    with pytest.raises(MissionFileError, match="file not found"):
        read_csv(str(tmp_path / "nope.csv"), required=("time",))
    p = write(tmp_path, "e.csv", "# only a comment\n")
    with pytest.raises(MissionFileError, match="no header"):
        read_csv(p, required=("time",))


def test_duplicate_header_and_not_utf8(tmp_path):
    p = write(tmp_path, "d.csv", "time,time\n1,2\n")
    with pytest.raises(MissionFileError, match="duplicate column"):
        read_csv(p, required=("time",))
    q = tmp_path / "latin1.csv"
    q.write_bytes(b"id,x\n1,2\n\xe9t\xe9,3\n")
    with pytest.raises(MissionFileError) as e:
        read_csv(str(q), required=("x",), text=("id",))
    assert e.value.line == 3 and "UTF-8" in str(e.value)


def test_defaults_and_text(tmp_path):
    p = write(tmp_path, "m.csv", "id,v,s\nA,1,\nB,2,0.5\n")
    t = read_csv(p, required=("id", "v"), optional=("s", "src"), text=("id", "src"),
                 defaults={"s": 0.3, "src": "manual"})
    assert list(t["id"]) == ["A", "B"]
    np.testing.assert_array_equal(t["s"], [0.3, 0.5])
    assert list(t["src"]) == ["manual", "manual"]


def test_write_read_round_trip(tmp_path):
    p = str(tmp_path / "sub" / "x.csv")
    vals = np.array([0.1, 1 / 3, 1e-300, -2.5e12])
    write_csv(p, ["name", "v", "n"], [["a", "b,c", "d", "e"], vals, np.arange(4)])
    assert Path(p).read_text().splitlines()[0] == "name,v,n"   # header first: QGIS's delimited text opens it
    t = read_csv(p, required=("name", "v", "n"), text=("name",))
    np.testing.assert_array_equal(t["v"], vals)            # bit-exact
    assert list(t["name"]) == ["a", "b,c", "d", "e"]
    assert list(t.lines) == [2, 3, 4, 5]
    Path(p).write_text("# made by hand\n" + Path(p).read_text())   # the reader keeps comment lines
    assert list(read_csv(p, required=("name", "v", "n"), text=("name",)).lines) == [3, 4, 5, 6]


def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    p = str(tmp_path / "f.txt")
    atomic_write_text(p, "old")
    with pytest.raises(RuntimeError):
        with atomic_path(p) as tmp:
            with open(tmp, "w") as f:
                f.write("new")
            raise RuntimeError("boom")
    assert Path(p).read_text() == "old"
    assert os.listdir(tmp_path) == ["f.txt"]
    atomic_write_text(p, "new")
    assert Path(p).read_text() == "new"
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(p).st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.parametrize("text, hint", [
    ("time;lat;lon;h\n1,5;48,9;8,9;250\n", "separated by ';': the format is comma-separated, with '.'"),
    ("time\tlat\tlon\th\n1.5\t48.9\t8.9\t250\n", "separated by tabs"),
    ("TIME,Lat,lon,H\n1.5,48.9,8.9,250\n", "lower case (TIME -> time, Lat -> lat, H -> h)"),
])
def test_a_spreadsheet_export_is_told_what_differs(tmp_path, text, hint):
    """A header that is one field with another separator, or the names in capitals:
    the error says so (the first line, with the header), not only 'missing columns'."""
    p = write(tmp_path, "gps.csv", text)
    with pytest.raises(MissionFileError, match="line 1: missing required column") as e:
        read_csv(p, required=("time", "lat", "lon", "h"))
    assert hint in str(e.value)
