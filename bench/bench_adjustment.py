"""Benchmark of the aerotriangulation (core/adjustment) against scipy.optimize.least_squares.

Usage: OPENBLAS_NUM_THREADS=1 PYTHONPATH=/tmp/pp .venv/bin/python bench/bench_adjustment.py
       [--ls-max N] [n_points ...]          (default 1000 10000 100000, --ls-max 20000)

For each size: synthetic 3-strip block (tests/core/adjustment_synthetic.py). One Bundle
set-up (forward intersection of the a priori rays = the start values, pixel scales) is
timed on its own ("setup"); then both solvers start from the same start values:

* ours: Bundle.iterate(), Gauss-Newton/Levenberg-Marquardt on the normal equations
  with the object points eliminated by the Schur complement;
* least_squares: scipy.optimize.least_squares(method="trf", tr_solver="lsmr",
  x_scale="jac") on the same whitened residuals (image, control points, a priori
  constraints) with the sparse Jacobian of the same analytic partials (so its sparsity
  is the true one), LSMR atol = btol = 1e-14 (with the defaults the inexact steps stall
  0.14 sigma short of the optimum).

Same convergence tolerance (CONVERGENCE below): both stop when the relative decrease of
the cost in an iteration is at most FTOL (ours: AdjustmentSettings.cost_tolerance;
least_squares: ftol); the step and gradient criteria are disabled in both (ours:
tolerance = 0; least_squares: xtol = gtol = None).

Times are the best of repeats(n) runs (5 up to 2000 points, 2 up to 20000, else 1) for
both solvers alike. Reported: time of the set-up and of each solver (wall, perf_counter; and CPU time,
process_time, which the other jobs on a shared machine disturb less), peak memory of
our set-up + solve and of a whole run with the quality figures (tracemalloc, separate
passes, since tracing slows the code), peak memory of least_squares (tracemalloc),
iterations (ours: Gauss-Newton steps; least_squares: Jacobian evaluations), and the
difference of the two solutions (relative norm, largest difference in standard
deviations of the unknowns).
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
FTOL = 1e-14
CONVERGENCE = dict(tolerance=0.0, cost_tolerance=FTOL)        # ours; least_squares: ftol=FTOL


def settings():
    return AdjustmentSettings(**CONVERGENCE)


def ls_solve(b):
    """least_squares from the start values of Bundle ``b`` (its state is changed)."""
    from scipy.optimize import least_squares
    prob = b.problem
    geom, params, pts = b.geom, b.params, b.points
    cols, psig, prior, _ = params.prior_terms()
    ctrl = np.all(np.isfinite(pts.ctrl_sigma), axis=1)
    sig = np.repeat(prob.observations.sigma_px, 2)
    nf, npt = params.n_free, pts.ids.size
    x0 = np.concatenate([params.free_vector(), pts.X.ravel()])
    ci = np.flatnonzero(ctrl)
    n_jac = [0]

    def set_x(x):
        params.apply_step(x[:nf] - params.free_vector())
        return x[nf:].reshape(-1, 3)

    def fun(x):
        X = set_x(x)
        r = geom.evaluate(params, X, pts.pidx, jac=False).res.ravel() / sig
        return np.concatenate([r, ((X[ctrl] - pts.ctrl_xyz[ctrl]) / pts.ctrl_sigma[ctrl]).ravel(),
                               (x[:nf][cols] - prior) / psig])

    def jac(x):
        n_jac[0] += 1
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

    t, c = time.perf_counter(), time.process_time()
    sol = least_squares(fun, x0, jac=jac, method="trf", tr_solver="lsmr", x_scale="jac",
                        ftol=FTOL, xtol=None, gtol=None, max_nfev=200,
                        tr_options={"atol": 1e-14, "btol": 1e-14, "maxiter": 20000})
    return sol.x, time.perf_counter() - t, time.process_time() - c, n_jac[0], sol.status


def _peak(fn):
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2 ** 20
    finally:
        tracemalloc.stop()


def _solve(prob):
    b = Bundle(prob, settings())
    b.iterate()
    return b


def repeats(n_points):
    """Timings are the best of this many runs (the machine is shared with other jobs)."""
    return 5 if n_points <= 2000 else 2 if n_points <= 20000 else 1


def run(n_points, ls_max=20000):
    t = time.perf_counter()
    prob, truth = make_block(seed=1, strips=BLOCK, n_points=n_points, offset_sigma=np.radians(0.01))
    t_gen = time.perf_counter() - t
    reps = repeats(n_points)
    best = None
    for _ in range(reps):
        t, c = time.perf_counter(), time.process_time()
        bundle = Bundle(prob, settings())
        t_setup, c_setup = time.perf_counter() - t, time.process_time() - c
        x_start = (bundle.params.snapshot(), bundle.points.X.copy())
        t, c = time.perf_counter(), time.process_time()
        converged, its = bundle.iterate()
        t_solve, c_solve = time.perf_counter() - t, time.process_time() - c
        if best is not None:
            t_setup, c_setup = min(t_setup, best[0]), min(c_setup, best[1])
            t_solve, c_solve = min(t_solve, best[2]), min(c_solve, best[3])
        best = (t_setup, c_setup, t_solve, c_solve)
    t = time.perf_counter()
    res = Bundle(prob, settings()).run()
    t_run = time.perf_counter() - t
    peak_solve = _peak(lambda: _solve(prob))
    peak_run = _peak(lambda: Bundle(prob, settings()).run())
    line = {"points": n_points, "repeats_best_of": reps, "observations": len(prob.observations), "unknowns_calibration":
            bundle.params.n_free, "generate_s": round(t_gen, 2), "setup_s": round(t_setup, 3),
            "ours_solve_s": round(t_solve, 3),
            "setup_cpu_s": round(c_setup, 3), "ours_solve_cpu_s": round(c_solve, 3),
            "ours_setup_plus_solve_s": round(t_setup + t_solve, 3),
            "ours_run_with_quality_s": round(t_run, 3), "ours_peak_solve_MiB": round(peak_solve, 1),
            "ours_peak_run_MiB": round(peak_run, 1), "ours_iterations": its, "converged": converged,
            "sigma0": round(res.quality["sigma0"], 4)}
    if n_points <= ls_max:
        mine = np.concatenate([bundle.params.free_vector(), bundle.points.X.ravel()])
        sd = np.concatenate([res.quality["param_sigma"], res.quality["point_sigma"].ravel()])
        bundle.params.restore(x_start[0])
        bundle.points.X = x_start[1].copy()
        t_ls = c_ls = np.inf
        for _ in range(reps):
            bundle.params.restore(x_start[0])
            bundle.points.X = x_start[1].copy()
            x, t1, c1, n_jac, status = ls_solve(bundle)
            t_ls, c_ls = min(t_ls, t1), min(c_ls, c1)
        bundle.params.restore(x_start[0])
        bundle.points.X = x_start[1].copy()
        peak_ls = _peak(lambda: ls_solve(bundle))
        scale = np.maximum(np.abs(mine), sd)
        line.update({"least_squares_s": round(t_ls, 3), "least_squares_cpu_s": round(c_ls, 3),
                     "speedup_solve_cpu": round(c_ls / c_solve, 1), "least_squares_peak_MiB": round(peak_ls, 1),
                     "least_squares_jacobians": n_jac, "least_squares_status": status,
                     "speedup_solve": round(t_ls / t_solve, 1),
                     "speedup_setup_plus_solve": round(t_ls / (t_setup + t_solve), 1),
                     "rel_diff_norm": float(np.linalg.norm(x - mine) / np.linalg.norm(mine)),
                     "max_rel_diff": float(np.max(np.abs(x - mine) / scale)),
                     "max_diff_in_sigmas": float(np.max(np.abs(x - mine) / sd))})
    return line


if __name__ == "__main__":
    args = sys.argv[1:]
    ls_max = 20000
    if "--ls-max" in args:
        k = args.index("--ls-max")
        ls_max = int(args[k + 1])
        del args[k:k + 2]
    sizes = [int(a) for a in args] or [1000, 10000, 100000]
    print({"convergence": {"ours": CONVERGENCE, "least_squares": {"ftol": FTOL, "xtol": None, "gtol": None}}})
    for n in sizes:
        print(run(n, ls_max), flush=True)
