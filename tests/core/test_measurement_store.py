"""The GeoPackage measurement store (core/measurement/store.py): one committed
transaction per change, CSV exchange in the documented formats, strict errors, a killed writer loses
nothing it confirmed."""
import sys
import textwrap

import numpy as np
import pytest

from killed_process import child_env, kill_after_line
from threeline.core.errors import InputError, OutputError
from threeline.core.io.measurements_io import read_measurements
from threeline.core.io.rectified_measurements_io import read_rectified_measurements
from threeline.core.measurement.store import Measurement, MeasurementStore, default_store_path


def test_put_get_replace_delete(tmp_path):
    path = tmp_path / "m.threeline.gpkg"
    with MeasurementStore(path) as st:
        a = Measurement("P1", "strip01", "nadir", 10.25, 20.5)
        assert st.put(a) is None
        assert st.get("strip01", "P1", "nadir") == a
        b = Measurement("P1", "strip01", "nadir", 11.0, 21.0, 0.2, "auto")
        assert st.put(b) == a
        assert len(st) == 1 and st.get(*b.key) == b
        assert st.delete(*b.key) == b and st.delete(*b.key) is None
        assert len(st) == 0
        st.add_point("T1", "tie")
        assert st.points() == {"T1": "tie"}
    # a GeoPackage QGIS/OGR can open; WAL journal
    from osgeo import ogr
    ds = ogr.Open(str(path))
    assert ds.GetDriver().GetName() == "GPKG"
    assert {ds.GetLayer(i).GetName() for i in range(ds.GetLayerCount())} >= {"measurements", "threeline_points"}
    import sqlite3
    assert sqlite3.connect(path).execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_bad_values_and_files_are_named(tmp_path):
    with MeasurementStore(tmp_path / "s.gpkg") as st:
        with pytest.raises(InputError, match="P9 strip01/nadir: line and sample must be finite"):
            st.put(Measurement("P9", "strip01", "nadir", float("nan"), 1.0))
        with pytest.raises(InputError, match="sigma_px must be positive"):
            st.put(Measurement("P9", "strip01", "nadir", 1.0, 1.0, 0.0))
        with pytest.raises(InputError, match="source 'guess'"):
            st.put(Measurement("P9", "strip01", "nadir", 1.0, 1.0, 0.3, "guess"))
        assert len(st) == 0
    bad = tmp_path / "bad.gpkg"
    bad.write_text("not sqlite")
    with pytest.raises(InputError, match="bad.gpkg"):
        MeasurementStore(bad)
    with pytest.raises(OutputError, match="save the project"):
        default_store_path(tmp_path / "mission.json")


def test_default_place_is_never_the_mission_folder(tmp_path):
    mission = tmp_path / "flight7" / "mission.json"
    assert default_store_path(mission, tmp_path / "work" / "p.qgz") == str(tmp_path / "work" / "flight7.threeline.gpkg")
    assert default_store_path(mission.parent, None, tmp_path / "profile") == \
        str(tmp_path / "profile" / "threeline" / "flight7.threeline.gpkg")


def test_csv_round_trip(sample_mission_dir, tmp_path):
    src = sample_mission_dir / "measurements.csv"
    ref = read_measurements(src)
    with MeasurementStore(tmp_path / "s.gpkg") as st:
        assert st.import_csv(src) == len(ref)
        assert st.import_csv(src, replace=False) == 0
        out = tmp_path / "out.csv"
        assert st.export_csv(out) == len(ref)
    back = read_measurements(out)
    key = lambda m: sorted(zip(m.strip, m.ids, m.channel, m.line, m.sample, m.sigma_px, m.source))  # noqa: E731
    assert key(back) == key(ref)


def test_rectified_round_trip(tmp_path):
    rect = tmp_path / "rectified_measurements.csv"
    rect.write_text("id,strip,channel,x,y,h,sigma_m\nA,s1,nadir,100.5,200.25,300.0,\nB,s1,forward,1,2,3,0.5\n")
    calls = []

    def to_strip(strip, channel, xyz):
        calls.append((strip, channel, xyz.copy()))
        return xyz[:, 0] + 1, xyz[:, 1] + 2, np.ones(len(xyz), bool)
    with MeasurementStore(tmp_path / "s.gpkg") as st:
        assert st.import_rectified_csv(rect, to_strip) == 2
        a = st.get("s1", "A", "nadir")
        assert (a.line, a.sample, a.plane) == (101.5, 202.25, (100.5, 200.25, 300.0))
        st.put(Measurement("C", "s1", "nadir", 5.0, 6.0))          # an L0 measurement: no plane point
        out = tmp_path / "out.csv"
        assert st.export_rectified_csv(out) == 2
    r = read_rectified_measurements(out)
    assert sorted(r.ids) == ["A", "B"]
    assert np.allclose(r.xyz[list(r.ids).index("A")], [100.5, 200.25, 300.0])
    bad = tmp_path / "bad.csv"
    bad.write_text("id,strip,channel,x,y,h,sigma_m\nA,s1,nadir,1,2,3,-1\n")
    with pytest.raises(Exception, match=r"bad.csv.*line 2.*sigma_m"):
        read_rectified_measurements(bad)
    with MeasurementStore(tmp_path / "t.gpkg") as st:
        with pytest.raises(InputError, match=r"rectified_measurements.csv: point 'B' \(s1/forward\) does not project"):
            st.import_rectified_csv(rect, lambda s, c, x: (x[:, 0], x[:, 1], np.zeros(len(x), bool)))
        assert len(st) == 0


def test_a_killed_writer_loses_nothing_confirmed(tmp_path):
    path = tmp_path / "kill.gpkg"
    script = textwrap.dedent(f"""
        import sys, time
        from threeline.core.measurement.store import Measurement, MeasurementStore
        st = MeasurementStore({str(path)!r})
        for i in range(25):
            st.put(Measurement("P%02d" % i, "strip01", "nadir", i + 0.125, 2 * i + 0.5))
        print("CONFIRMED", flush=True)
        time.sleep(60)
    """)
    assert kill_after_line([sys.executable, "-c", script], "CONFIRMED", child_env()) == "CONFIRMED"
    with MeasurementStore(path) as st:
        rows = st.all()
    assert len(rows) == 25
    assert rows[7] == Measurement("P07", "strip01", "nadir", 7.125, 14.5)
