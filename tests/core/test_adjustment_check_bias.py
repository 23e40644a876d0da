"""Check points far off their sigmas with the control points fitted: a systematic error
the adjustment bent around (here: GPS and trajectory heights of another datum, 33.5 m
below the ellipsoidal ones, as orthometric heights in California)."""
from __future__ import annotations

import shutil

import numpy as np
from sim_fixtures import mini_mission  # noqa: F401

from threeline.core.adjustment.loop import adjust_mission
from threeline.core.adjustment.quality import check_bias
from threeline.core.io.mission_io import load_mission


def _shift_heights(folder, dh):
    for f in list(folder.glob("strips/*/trajectory.csv")) + list(folder.glob("strips/*/gps.csv")):
        rows = f.read_text(encoding="utf-8").splitlines()
        k = rows[0].split(",").index("h")
        out = [rows[0]]
        for r in rows[1:]:
            p = r.split(",")
            p[k] = repr(float(p[k]) + dh)
            out.append(",".join(p))
        f.write_text("\n".join(out) + "\n", encoding="utf-8")


def test_a_height_datum_offset_is_named_by_the_check_points(mini_mission, tmp_path):
    folder, _ = mini_mission
    shifted = tmp_path / "mission"
    shutil.copytree(folder, shifted)
    _shift_heights(shifted, -33.5)
    q = adjust_mission(load_mission(shifted), None, 1).quality
    assert q["check"]["rmse_z_m"] > 10.0 and q["control"]["rmse_z_m"] < 1.0     # bent around the control
    hits = [w for w in q["warnings"] if w.startswith("check points are")]
    assert len(hits) == 1 and "off in z" in hits[0] and "heights of another datum" in hits[0], q["warnings"]
    q0 = adjust_mission(load_mission(folder), None, 1).quality
    assert not [w for w in q0["warnings"] if w.startswith("check points are")]


def test_check_bias_needs_a_large_and_common_error():
    rng = np.random.default_rng(3)
    sig = np.full((50, 3), 0.1)
    assert check_bias(rng.normal(0, 0.1, (50, 3)), sig) is None           # at their sigmas
    assert check_bias(rng.normal(0, 0.5, (50, 3)), sig) is None           # 5 sigma: no
    d = rng.normal(0, 0.1, (50, 3))
    d[:, 0] += 3.0
    w = check_bias(d, sig)
    assert w and "off in x" in w and "mean +3.0" in w and "datum" not in w  # a planimetric offset
    d = rng.normal(0, 2.0, (50, 3))                                       # large but no common offset
    w = check_bias(d, sig)
    assert w and "mean" not in w and "datum" not in w
