"""The block adjustment at scale (issue 16): in the reduced normal equations of the
calibration unknowns (Schur complement of the object points, core/adjustment/bundle.py)
the block of two strips is zero exactly when no point is observed in both, on a small
geometry-only block (3 parallel lines 1.6 km apart with a 3 km swath, one cross
strip); and the block solves to the true shared boresight."""
from __future__ import annotations

import numpy as np
from adjustment_synthetic import make_grid_block

from threeline.core.adjustment.bundle import AdjustmentSettings, Bundle


def _strip_blocks(S, labels, names):
    cols = {n: [k for k, lab in enumerate(labels) if lab.startswith(n + ".")] for n in names}
    return {(a, b): S[np.ix_(cols[a], cols[b])] for a in names for b in names}


def test_reduced_normals_are_zero_between_strips_without_common_points():
    problem, truth = make_grid_block(4, seed=3)
    names = list(problem.strips)
    assert names == ["L001", "L002", "L003", "X001"]
    obs = problem.observations
    shared = {(a, b): bool(set(obs.point_id[obs.strip == a]) & set(obs.point_id[obs.strip == b]))
              for a in names for b in names}
    # the layout: neighbouring lines overlap, L001 and L003 do not, the cross strip meets all
    assert not shared["L001", "L003"] and shared["L001", "L002"] and all(shared["X001", n] for n in names)
    bundle = Bundle(problem, AdjustmentSettings())
    S, *_ = bundle._reduce(bundle.normal_system(), 0.0)
    blocks = _strip_blocks(S, bundle.params.labels_of_columns(), names)
    for (a, b), block in blocks.items():
        assert block.shape == (6, 6)
        assert np.any(block != 0) == shared[a, b], (a, b)
    # the boresight couples with every strip
    bore = [k for k, lab in enumerate(bundle.params.labels_of_columns()) if lab.startswith("boresight.")]
    assert len(bore) == 3 and np.all(np.abs(S[bore]).sum(axis=1) > 0)
    result = bundle.run()
    est = result.params["boresight"].value
    # from 0 (a priori) to the true (0.2, -0.15, 0.3) deg within 0.02 deg
    assert result.converged and np.degrees(np.abs(est - truth["boresight"])).max() < 0.02
