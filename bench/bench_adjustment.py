"""Benchmark of the aerotriangulation (core/adjustment) against scipy.optimize.least_squares.

Usage: PYTHONPATH=/tmp/pp .venv/bin/python bench/bench_adjustment.py [n_points ...]
For each size: synthetic 3-strip block (tests/core/adjustment_synthetic.py), our Schur
complement Gauss-Newton vs least_squares (trf, sparse Jacobian from our analytic
partials, same residuals and weights) on the same problem; time, peak memory
(tracemalloc) and the largest difference of the solutions relative to the sigmas.
least_squares is run up to ``--ls-max`` points.
"""
import os
import sys
import time
import tracemalloc

import numpy as np
import scipy.sparse as sp

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "core"))

from threeline.core.adjustment.bundle import AdjustmentSettings, Bundle  # noqa: E402

from adjustment_synthetic import make_block  # noqa: E402

BLOCK = (("n1", 30.0, 0.0), ("s1", 210.0, 0.0), ("n2", 30.0, 900.0))


def ls_solve(prob):
    from scipy.optimize import least_squares
    b = Bundle(prob, AdjustmentSettings())
    geom, params, pts = b.geom, b.params, b.points
    cols, psig, prior, _ = params.prior_terms()
    ctrl = np.all(np.isfinite(pts.ctrl_sigma), axis=1)
    sig = np.repeat(prob.observations.sigma_px, 2)
    nf, npt = params.n_free, pts.ids.size
    x0 = np.concatenate([params.free_vector(), pts.X.ravel()])

    def set_x(x):
        params.apply_step(x[:nf] - params.free_vector())
        return x[nf:].reshape(-1, 3)

    def fun(x):
        X = set_x(x)
        r = geom.evaluate(params, X, pts.pidx, jac=False).res.ravel() / sig
        return np.concatenate([r, ((X[ctrl] - pts.ctrl_xyz[ctrl]) / pts.ctrl_sigma[ctrl]).ravel(),
                               (x[:nf][cols] - prior) / psig])

    ci = np.flatnonzero(ctrl)

    def jac(x):
        X = set_x(x)
        ev = geom.evaluate(params, X, pts.pidx, jac=True)
        n = ev.JX.shape[0]
        rr = np.repeat(np.arange(2 * n), 3)
        cc = (3 * pts.pidx[:, None, None] + np.arange(3)[None, None, :]).repeat(2, axis=1).ravel()
        JX = sp.csr_matrix((ev.JX.ravel(), (rr, cc)), shape=(2 * n, 3 * npt))
        top = sp.hstack([ev.J, JX]).multiply(1.0 / sig[:, None])
        c_rows = sp.csr_matrix((1.0 / pts.ctrl_sigma[ctrl].ravel(),
                                (np.arange(3 * ci.size), nf + (3 * ci[:, None] + np.arange(3)).ravel())),
                               shape=(3 * ci.size, nf + 3 * npt))
        p_rows = sp.csr_matrix((1.0 / psig, (np.arange(cols.size), cols)), shape=(cols.size, nf + 3 * npt))
        return sp.vstack([top, c_rows, p_rows]).tocsr()

    t = time.perf_counter()
    # tight inner LSMR tolerances: with the defaults the inexact steps stall short of
    # the optimum (0.14 sigma away at 1k points)
    sol = least_squares(fun, x0, jac=jac, method="trf", tr_solver="lsmr", x_scale="jac",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200,
                        tr_options={"atol": 1e-14, "btol": 1e-14, "maxiter": 20000})
    return sol.x, time.perf_counter() - t


def run(n_points, ls_max=20000):
    t = time.perf_counter()
    prob, truth = make_block(seed=1, strips=BLOCK, n_points=n_points, offset_sigma=np.radians(0.01))
    t_gen = time.perf_counter() - t
    # time to the solution (set-up with approximations + iterations), then the quality
    t = time.perf_counter()
    bundle = Bundle(prob, AdjustmentSettings())
    bundle.iterate()
    t_solve = time.perf_counter() - t
    t = time.perf_counter()
    res = Bundle(prob, AdjustmentSettings()).run()
    t_run = time.perf_counter() - t
    # peak memory of a whole run (tracemalloc slows it: separate pass)
    tracemalloc.start()
    Bundle(prob, AdjustmentSettings()).run()
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    line = {"points": n_points, "observations": len(prob.observations), "generate_s": round(t_gen, 2),
            "ours_solve_s": round(t_solve, 3), "ours_with_quality_s": round(t_run, 3),
            "ours_peak_MiB": round(peak, 1), "iterations": res.iterations,
            "sigma0": round(res.quality["sigma0"], 4)}
    t_ours = t_solve
    if n_points <= ls_max:
        x, t_ls = ls_solve(prob)
        mine = np.concatenate([res.params.free_vector(), res.points.X.ravel()])
        sd = np.concatenate([res.quality["param_sigma"], res.quality["point_sigma"].ravel()])
        scale = np.maximum(np.abs(mine), sd)
        line.update({"least_squares_s": round(t_ls, 3), "speedup": round(t_ls / t_ours, 1),
                     "rel_diff_norm": float(np.linalg.norm(x - mine) / np.linalg.norm(mine)),
                     "max_rel_diff": float(np.max(np.abs(x - mine) / scale)),
                     "max_diff_in_sigmas": float(np.max(np.abs(x - mine) / sd))})
    return line


if __name__ == "__main__":
    sizes = [int(a) for a in sys.argv[1:]] or [1000, 10000, 100000]
    for n in sizes:
        print(run(n), flush=True)
