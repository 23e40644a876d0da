"""report.html: settings, statistics, tables and plots of an adjustment.

Plots (matplotlib, Agg backend, inline PNG; omitted with a note when matplotlib is
missing): image residual vectors per strip and channel in image coordinates, check
point differences in planimetry and height, and the attitude corrections of every strip
over time (deg).
"""
from __future__ import annotations

import base64
import html
import io

import numpy as np

from ..io.atomic import atomic_write_text
from ..progress import Progress
from .observations import CHECK, CONTROL
from .parameters import file_unit_name, file_units


def _png(fig, progress):
    """The figure as an inline PNG; canceled before the rendering, the slow part."""
    progress.check()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    return f'<img alt="plot" src="data:image/png;base64,{base64.b64encode(buf.getvalue()).decode()}"/>'


def _plots(result, progress):
    progress.check()
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        return ["<p>(matplotlib is not installed: no plots)</p>"]

    def subplots(rows, cols, figsize, **kw):
        # matplotlib's object API: no pyplot, no global backend switch in the QGIS process
        fig = Figure(figsize=figsize)
        FigureCanvasAgg(fig)
        return fig, fig.subplots(rows, cols, **kw)
    progress.check()
    from .outputs import strip_correction
    out = []
    q = result.quality
    obs = result.problem.observations
    act = q["active_rows"]
    v = result.normal.res
    strips = list(result.problem.strips)
    chans = ["forward", "nadir", "backward"]
    fig, axes = subplots(len(strips), 3, figsize=(12, 3.2 * len(strips)), squeeze=False)
    vmax = max(float(np.max(np.abs(v))) if v.size else 1.0, 1e-6)
    for i, s in enumerate(strips):
        for j, ch in enumerate(chans):
            ax = axes[i, j]
            m = (obs.strip[act] == s) & (obs.channel[act] == ch)
            if m.any():
                sc = 0.05 * result.problem.strips[s].n_lines / vmax
                ax.quiver(obs.sample[act][m], obs.line[act][m], v[m, 1] * sc, v[m, 0] * sc,
                          angles="xy", scale_units="xy", scale=1.0, width=0.003)
                ax.invert_yaxis()
            ax.set_title(f"{s} {ch} (arrow: {vmax:.2f} px = 5% of the strip)", fontsize=8)
            ax.set_xlabel("sample", fontsize=7)
            ax.set_ylabel("line", fontsize=7)
            ax.tick_params(labelsize=6)
    out.append("<h3>Image residuals</h3>" + _png(fig, progress))
    progress.set(0.6)
    progress.check()
    chk = q.get(CHECK, {})
    if chk.get("n"):
        d = np.asarray(chk["differences"])
        fig, ax = subplots(1, 2, figsize=(10, 4))
        ax[0].scatter(d[:, 0], d[:, 1], s=8)
        ax[0].set_xlabel("dx (m)")
        ax[0].set_ylabel("dy (m)")
        ax[0].set_title("check points: planimetric differences")
        ax[0].axis("equal")
        ax[1].hist(d[:, 2], bins=20)
        ax[1].set_xlabel("dz (m)")
        ax[1].set_title("check points: height differences")
        out.append("<h3>Check point differences</h3>" + _png(fig, progress))
    progress.set(0.8)
    progress.check()
    fig, axes = subplots(1, 3, figsize=(12, 3.2))
    for s in strips:
        st = result.problem.strips[s]
        t0, t1 = st.t_span
        t = np.linspace(t0, t1, 300)
        c = np.degrees(strip_correction(result, s).attitude_correction(t))
        for a in range(3):
            axes[a].plot(t - t0, c[:, a], label=s)
    for a, nm in enumerate(("roll", "pitch", "heading")):
        axes[a].set_title(f"{nm} correction (deg)", fontsize=9)
        axes[a].set_xlabel("time in strip (s)", fontsize=8)
        axes[a].legend(fontsize=6)
    out.append("<h3>Trajectory attitude corrections over time</h3>" + _png(fig, progress))
    return out


def _table(rows, header):
    h = "".join(f"<th>{html.escape(str(x))}</th>" for x in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(x))}</td>" for x in r) + "</tr>" for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"


def _fmt(x):
    if isinstance(x, (float, np.floating)):
        return f"{x:.6g}"
    return str(x)


def write_report(path, result, progress=None) -> str:
    """Write report.html (module docstring) atomically; ``progress``: a Progress or
    feedback (canceled between the plots). Returns ``path``."""
    progress = Progress.wrap(progress)
    progress.set(0.0, "writing the report")
    q = result.quality
    st = result.settings
    parts = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>ThreeLine aerotriangulation</title>",
             "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin:1em 0}"
             "td,th{border:1px solid #aaa;padding:2px 6px;font-size:12px}th{background:#eee}"
             ".warn{color:#a40}</style></head><body>",
             "<h1>Aerotriangulation with system calibration</h1>"]
    parts.append("<h2>Settings</h2>" + _table(sorted((k, v) for k, v in vars(st).items()), ["setting", "value"]))
    parts.append("<h2>Statistics</h2>" + _table([
        ("converged", result.converged), ("iterations", result.iterations),
        ("sigma0 a posteriori", q["sigma0"]), ("observations (incl. control, constraints)", q["observations"]),
        ("image observations", q["image_observations"]), ("unknowns", q["unknowns"]),
        ("redundancy", q["redundancy"]), ("image RMS (px)", q["image_rmse_px"]),
        ("image RMS line / sample (px)", f"{q['image_rmse_line_px']:.3f} / {q['image_rmse_sample_px']:.3f}"),
        ("time (s)", result.timing.get("total_s", float("nan")))], ["quantity", "value"]))
    if getattr(result, "loop", None):
        mech = result.loop.get("mechanization")
        if mech:
            parts.append(f"<p>Every loop mechanizes the raw IMU/GPS: method {html.escape(mech['method'])}, "
                         f"IMU stochastic model {html.escape(mech['imu_grade'])}.</p>")
        parts.append("<h2>Mechanization / adjustment loop</h2>" + _table(
            [(x["loop"], x["max_change_deg"], x.get("sigma0")) for x in result.loop["history"]],
            ["loop", "max change of the INS corrections (deg)", "sigma0"]))
    for role in (CONTROL, CHECK):
        e = q.get(role, {})
        if e.get("n"):
            rows = [(k, v) for k, v in e.items() if k.startswith(("rmse", "max", "n"))]
            parts.append(f"<h2>{role.title()} points</h2>" + _table(rows, ["quantity", "value"]))
    rows = []
    for b in result.params.blocks.values():
        ps = getattr(b, "posterior_sigma", np.zeros(b.size))
        for i, lab in enumerate(b.labels):
            if b.status(i) == "fixed" and b.value[i] == 0 and "camera" in b.name:
                continue
            u = b.unit[i]
            rows.append((lab, file_units(b.value[i], u), file_units(ps[i], u), file_unit_name(u), b.status(i)))
    parts.append("<h2>Calibration unknowns</h2>" + _table(rows, ["parameter", "value", "sigma", "unit", "status"]))
    gt = q.get("global_test", {})
    if gt.get("passed") is not None:
        parts.append(f"<h2>Model test</h2><p>Attitude model <b>{html.escape(st.attitude_model)}</b>: "
                     f"global chi-square test of v<sup>T</sup>Pv = {gt['vtpv']:.1f} against "
                     f"{gt['limit']:.1f} (alpha {gt['alpha']}, redundancy {q['redundancy']}): "
                     f"<b>{'passed' if gt['passed'] else 'failed'}</b> &mdash; {html.escape(gt['note'])}.</p>")
    det = q["determinability"]
    parts.append("<h2>What the data determine</h2><p>Separability (docs/formats.md, section 3): a roll offset r0 "
                 "commutes exactly with the boresight roll bw, so per strip only bw + r0 is observable; "
                 "p0/bp and h0/bk separate only through attitude changes. Combinations below are not "
                 "determined by the image data; their split comes from the a priori sigmas.</p>")
    if det["undetermined"]:
        parts.append(_table([(" + ".join(f"{c:+.3f}*{k}" for k, c in d["combination"].items()),
                              d["eigenvalue_rel"]) for d in det["undetermined"]],
                            ["undetermined combination", "relative eigenvalue"]))
    else:
        parts.append("<p>All free parameters are determined by the image data.</p>")
    if q["warnings"]:
        parts.append("<h2>Warnings</h2><ul>" + "".join(f"<li class='warn'>{html.escape(w)}</li>"
                                                       for w in q["warnings"]) + "</ul>")
    parts.append("<h2>Gross errors</h2><p>Baarda data snooping (w-test, critical value "
                 f"{st.w_critical}); blunder handling: {html.escape(st.blunders)}. A point seen once per "
                 "channel has a single redundancy among its three line coordinates: an along-track blunder "
                 "there cannot be pinned to a channel, so such a point is rejected whole.</p>")
    if result.rejected:
        parts.append(_table([(r["key"], r["w_line"], r["w_sample"], r["reason"]) for r in result.rejected],
                            ["observation", "w line", "w sample", "reason"]))
    else:
        parts.append("<p>No observation rejected.</p>")
    if result.dropped_points:
        parts.append("<h3>Points not used</h3>" + _table(sorted(result.dropped_points.items()), ["point", "reason"]))
    parts += ["<h2>Plots</h2>"] + _plots(result, progress)
    parts.append("</body></html>")
    progress.check()
    atomic_write_text(path, "\n".join(parts))
    progress.set(1.0)
    return path
