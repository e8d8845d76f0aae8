#!/usr/bin/python3
"""The paper's Figs. 2-5 from the sweeps of `jamdem figures` (docs/results.md).

usage: /usr/bin/python3 figures.py DIR

DIR holds the result files of the three sweeps (docs/sweep.md, schema_version 1):
  curves_mu0.h5   pressure_curve, mu = 0, over protocol.strain_rate
  curves_mu04.h5  pressure_curve, mu = 0.4, over contact.slip x protocol.strain_rate
  moduli.h5       compact to pressure_target + biaxial test, mu = 0.4, same grid
and gets, beside them:
  fig2_p_phi, fig3_phi_c, fig4_moduli, fig5_psi6, error_vs_time (.png and .svg),
  results.csv (every point and fitted constant), results.md (the same as tables).

Every file is written at a temporary name beside it and renamed over the old one, and
each says it is jamdem's (the PNG text chunk Software, the SVG creator, a first line
`# written by jamdem figures` in the CSV, an HTML comment in the Markdown), so that
`jamdem figures` replaces it on a later call and leaves another program's file alone
(docs/reliability.md).

Every point is a mean over samples with its standard error (sample SD / sqrt(n)); every
fitted constant has its standard error. Each estimate carries the CPU time (core-seconds)
of the tasks behind it. phi_c is the low-pressure linear-branch estimate (phi_c_fit).
Log laws use the natural logarithm of the strain rate.
"""
import csv
import math
import os
import re
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from jamdem_files import put_file  # noqa: E402  (beside this script)
from jamdem_style import DPI, WIDTH, log_ticks, panel  # noqa: E402  (print sizes, rcParams)

RATE = "protocol.strain_rate"
SLIP = "contact.slip"
SLIPS = ["literal", "truncate"]
COLOR = {"literal": "C0", "truncate": "C2"}
TARGET_PHI_C_SE = 1e-3     # the paper quotes phi_c = 0.842: a resolution of 1e-3
TARGET_E_REL_SE = 0.02     # 2 % of E: resolves the 1.54 ratio of Fig. 4 in 1 % steps


WRITER = "jamdem figures (docs/results.md)"  # who the files say wrote them
PAPER_N = 1000  # disks per packing in the paper: a figure of fewer says it is not the paper's statistics

# Axis labels: the quantity's name, its symbol and its unit (docs/model.md: pressures and
# moduli in k_n, times in sqrt(rho d^2 / k_n), so strain rates in its inverse). A column
# not listed here is labelled from its own description and unit (Sweep.label).
SYMBOL = {
    "curve/phi": r"packing fraction $\phi$ (interior)",
    "curve/pressure": r"static pressure $p$",
    RATE: r"strain rate $\dot\varepsilon$",
    "phi_c_fit": r"$\phi_c$",
    "E": r"Young's modulus $E$",
    "nu": r"Poisson ratio $\nu$",
    "psi6": r"bond-orientational order $\psi_6$",
}
UNIT = {"k_n": r"$k_n$", "1": "", "": ""}
RATE_UNIT = r"$\sqrt{k_n / \rho d^2}$"  # 1 / the time unit


def greek(text):
    """A series label in mathtext: "mu = 0.4" as $\mu = 0.4$."""
    return text.replace("mu = ", r"$\mu$ = ")


def fail(msg):
    sys.exit("figures.py: " + msg)


# ---------------------------------------------------------------- reading

class Sweep:
    """The ok tasks of one sweep result file, as numpy columns."""

    def __init__(self, path):
        if not os.path.exists(path):
            fail(f"{path}: no such file (run `jamdem figures` first)")
        with h5py.File(path, "r") as f:
            if f.attrs.get("format", b"") not in ("jamdem-sweep", b"jamdem-sweep"):
                fail(f"{path}: not a jamdem sweep result file")
            version = int(f.attrs["schema_version"])
            if version != 1:
                fail(f"{path}: sweep schema_version {version}; this script reads version 1")
            s = f["summary"]
            status = s["status"][:].astype(str)
            self.path = path
            self.total = len(status)
            self.ok = status == "ok"
            self.failed = int((status == "failed").sum())
            self.pending = int((status == "pending").sum())
            self.col = {}
            self.meta = {}  # name -> (description, unit): the attributes the writer put on each column
            for k in s.keys():
                v = s[k][:]
                if v.dtype.kind in "OSU":
                    v = v.astype(str)
                self.col[k] = v[self.ok]
                self.describe(k, s[k])
            # CPU time of each task's own thread: unlike wall time x threads it does not grow
            # when other work shares the cores (a task runs on one thread at N = 1000)
            key = "timing/thread_cpu_seconds" if "timing/thread_cpu_seconds" in f else "timing/cpu_seconds"
            cpu = f[key][:] if key in f else np.full(self.total, np.nan)
            self.col["cpu_seconds"] = cpu[self.ok]
            # the profile and N, for the note on a figure that is not of the paper's statistics
            scene = f["sweep/scene"][()] if "sweep/scene" in f else b""
            scene = scene.decode() if isinstance(scene, bytes) else str(scene)
            found = re.search(r"figures, profile (\w+)", scene)
            self.profile = found.group(1) if found else ""
            n = s["n_particles"][:][self.ok] if "n_particles" in s else np.array([])
            self.n_particles = int(n.max()) if len(n) else 0
            self.curves = {}
            for t in self.col["task"]:
                g = f.get(f"tasks/{int(t):06d}/curve")
                if g is not None:
                    self.curves[int(t)] = {k: g[k][:] for k in g.keys()}
                    for k in g.keys():
                        self.describe("curve/" + k, g[k])

    def describe(self, key, ds):
        text = lambda v: v.decode() if isinstance(v, bytes) else str(v)
        if "description" in ds.attrs:
            self.meta[key] = (text(ds.attrs["description"]), text(ds.attrs.get("unit", "1")))

    def label(self, key):
        """The axis label of a column: its name and symbol (SYMBOL) or else its `description`
        attribute up to the first ';' (the quantity's declaration in jamdem), and its `unit`
        attribute in brackets unless dimensionless. A column without them (a grid key) is
        named as it is; the strain rate gets the inverse time unit."""
        if key == RATE:
            return f"{SYMBOL[RATE]} [{RATE_UNIT}]"
        if key not in self.meta:
            return SYMBOL.get(key, key)
        desc, unit = self.meta[key]
        desc = SYMBOL.get(key, desc.split(";")[0].strip())
        unit = UNIT.get(unit, unit)
        return desc if not unit else f"{desc} [{unit}]"

    def select(self, **eq):
        m = np.ones(len(self.col["task"]), bool)
        for k, v in eq.items():
            c = self.col[k.replace("__", ".")]
            m &= (c == v) if not isinstance(v, float) else np.isclose(c, v, rtol=1e-12, atol=0)
        return m

    def rates(self):
        return np.unique(self.col[RATE])[::-1]  # fastest first


def mean_se(x):
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return math.nan, math.nan, 0
    se = x.std(ddof=1) / math.sqrt(n) if n > 1 else math.nan
    return float(x.mean()), float(se), n


# ---------------------------------------------------------------- fits

def weighted_line(x, y, se):
    """y = a + b x by least squares, weights 1/se^2 where all se are finite and > 0
    (else unweighted); standard errors scaled by the reduced chi^2 (at least 1 point of
    freedom). Returns a, b, se_a, se_b."""
    x, y, se = map(lambda v: np.asarray(v, float), (x, y, se))
    ok = np.isfinite(x) & np.isfinite(y)
    x, y, se = x[ok], y[ok], se[ok]
    if len(x) < 2:
        return (math.nan,) * 4
    w = 1 / se**2 if np.all(np.isfinite(se) & (se > 0)) else np.ones_like(x)
    A = np.vstack([np.ones_like(x), x]).T
    W = np.diag(w)
    cov = np.linalg.inv(A.T @ W @ A)
    a, b = cov @ A.T @ W @ y
    dof = len(x) - 2
    if dof > 0:
        chi2 = float(((y - a - b * x) ** 2 * w).sum()) / dof
        cov = cov * max(chi2, 1e-300) if not np.all(w == 1) else cov * chi2
    else:
        cov = cov * math.nan
    return float(a), float(b), float(math.sqrt(cov[0, 0])), float(math.sqrt(cov[1, 1]))


def plateau_log_plateau(lx, y):
    """Continuous fit y = y1 for lx <= x1, linear from (x1, y1) to (x2, y2), y2 for
    lx >= x2 (lx = ln rate), by least squares over breakpoints between the data points
    (a grid of 40 per interval) with y1, y2 linear given x1, x2. Returns x1, x2, y1, y2
    and the residual sum, or None with fewer than 4 distinct rates."""
    lx, y = np.asarray(lx, float), np.asarray(y, float)
    ok = np.isfinite(lx) & np.isfinite(y)
    lx, y = lx[ok], y[ok]
    ux = np.unique(lx)
    if len(ux) < 4:
        return None
    grid = np.unique(np.concatenate([np.linspace(a, b, 40) for a, b in zip(ux[:-1], ux[1:])]))
    i1, i2 = np.triu_indices(len(grid), k=1)
    x1, x2 = grid[i1][:, None], grid[i2][:, None]
    t = np.clip((lx[None, :] - x1) / (x2 - x1), 0, 1)  # every breakpoint pair at once
    u = 1 - t
    a11, a12, a22 = (u * u).sum(1), (u * t).sum(1), (t * t).sum(1)
    b1, b2 = (u * y).sum(1), (t * y).sum(1)
    det = a11 * a22 - a12 * a12
    ok = det > 1e-12 * np.maximum(a11 * a22, 1e-300)
    det = np.where(ok, det, 1.0)
    y1, y2 = (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
    res = ((u * y1[:, None] + t * y2[:, None] - y[None, :]) ** 2).sum(1)
    res = np.where(ok, res, np.inf)
    k = int(np.argmin(res))  # among equal residuals the first pair in (x1, x2) order
    return float(grid[i1[k]]), float(grid[i2[k]]), float(y1[k]), float(y2[k]), float(res[k])


# ---------------------------------------------------------------- records

class Table:
    """Rows for results.csv and results.md: every estimate with its SE, n and CPU time."""

    def __init__(self):
        self.rows = []

    def add(self, figure, quantity, series, rate, value, se, n, cpu, note=""):
        self.rows.append(dict(figure=figure, quantity=quantity, series=series,
                              rate="" if rate is None else f"{rate:.3g}",
                              value=value, se=se, n=n, cpu_seconds=cpu, note=note))

    def write(self, d):
        def write_csv(f):
            f.write(f"# written by {WRITER}\n")  # a comment line: csv readers skip it with comment="#"
            w = csv.DictWriter(f, fieldnames=list(self.rows[0].keys()), lineterminator="\n")
            w.writeheader()
            for r in self.rows:
                w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
        put_file(os.path.join(d, "results.csv"), write_csv)
        put_file(os.path.join(d, "results.md"), self.write_md)

    def write_md(self, f):
        f.write(f"<!-- written by {WRITER} -->\n"
                "# jamdem figures: every number\n\n"
                "Mean over samples, its standard error (SE), the number of samples n and "
                "the CPU time (core-seconds) of the tasks behind it. Made by "
                "`figures.py` from the sweep files in this folder.\n")
        for fig in sorted({r["figure"] for r in self.rows}):
            f.write(f"\n## {fig}\n\n| quantity | series | strain rate | value | SE | n | CPU s | note |\n"
                    "|---|---|---|---|---|---|---|---|\n")
            for r in self.rows:
                if r["figure"] != fig:
                    continue
                f.write(f"| {r['quantity']} | {r['series']} | {r['rate']} | {fmt(r['value'])} | "
                        f"{fmt(r['se'])} | {r['n']} | {fmt(r['cpu_seconds'], 3)} | {r['note']} |\n")


def fmt(v, digits=5):
    if isinstance(v, str):
        return v
    if v is None or not np.isfinite(v):
        return "n/a"
    return f"{v:.{digits}g}"


NOTE = {"text": ""}  # the note every figure of this call carries (main sets it): "" for the paper's N


def save(fig, d, name):
    if NOTE["text"]:  # a small note in the lower right corner, in a strip kept free for it
        strip = 0.2 / fig.get_figheight()
        fig.get_layout_engine().set(rect=(0, strip, 1, 1 - strip))
        fig.text(0.995, 0.01 * strip, NOTE["text"], ha="right", va="bottom", fontsize=8, color="0.35")
    # the PNG text chunk Software and the SVG creator mark the picture as jamdem's; the SVG
    # has no date, so the same results give the same file
    marks = {"png": {"Software": WRITER}, "svg": {"Creator": WRITER, "Date": None}}
    for ext in ("png", "svg"):
        put_file(os.path.join(d, f"{name}.{ext}"),
                 lambda f: fig.savefig(f, format=ext, dpi=DPI, metadata=marks[ext]), binary=True)
    plt.close(fig)


# ---------------------------------------------------------------- figures

def mean_curve(sw, mask):
    """Mean p(phi) over the tasks in mask, target by target: phi, p, se_p, n."""
    tasks = [int(t) for t in sw.col["task"][mask] if int(t) in sw.curves]
    if not tasks:
        return None
    phi = np.array([sw.curves[t]["phi"] for t in tasks])
    p = np.array([sw.curves[t]["pressure"] for t in tasks])
    n = len(tasks)
    se = p.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.full(p.shape[1], np.nan)
    return phi.mean(axis=0), p.mean(axis=0), se, n


FIG2_RATES = [1.42e-3, 3.56e-4, 1.78e-4, 4.45e-5]  # the paper's Fig. 2


def fig2_rates(sw):
    """The paper's four rates among those run (all run when none of them is)."""
    have = [float(r) for r in sw.rates() if any(math.isclose(r, p, rel_tol=1e-9) for p in FIG2_RATES)]
    return have or [float(r) for r in sw.rates()]


def fig2(c0, c4, tab, d):
    fig, ax = plt.subplots(figsize=(WIDTH, 4.6), layout="constrained")
    colors = plt.cm.viridis(np.linspace(0, 0.85, max(1, len(fig2_rates(c4)))))
    for k, r in enumerate(fig2_rates(c4)):
        m = mean_curve(c4, c4.select(contact__slip="literal", protocol__strain_rate=float(r)))
        if m:
            ax.errorbar(m[0], m[1], yerr=m[2], marker="o", ms=3, lw=1, capsize=2,
                        color=colors[k], label=rf"$\mu$ = 0.4, $\dot\varepsilon$ = {r:.3g} (n = {m[3]})")
    slowest = fig2_rates(c0)[-1]  # 4.45e-5 in the paper
    m = mean_curve(c0, c0.select(protocol__strain_rate=float(slowest)))
    if m:
        ax.errorbar(m[0], m[1], yerr=m[2], marker="s", ms=3, lw=1, capsize=2, color="crimson",
                    label=rf"$\mu$ = 0, $\dot\varepsilon$ = {slowest:.3g} (n = {m[3]})")
    ax.set_xlabel(c4.label("curve/phi"))
    ax.set_ylabel(c4.label("curve/pressure"))
    ax.set_ylim(bottom=-0.001)
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 0.08))
    ins = ax.inset_axes([0.1, 0.52, 0.36, 0.42])
    for k, r in enumerate(fig2_rates(c0)):
        m = mean_curve(c0, c0.select(protocol__strain_rate=float(r)))
        if m:
            ins.plot(m[0], m[1], marker=".", lw=0.8, label=f"{r:.2g}")
    ins.locator_params(nbins=4)
    ins.set_xlabel(r"$\phi$", labelpad=1)
    ins.set_ylabel(r"$p$", labelpad=1)
    ins.legend(title=r"$\mu$ = 0, $\dot\varepsilon$:", loc="upper left", handlelength=1.2,
               borderaxespad=0.3, labelspacing=0.2)
    save(fig, d, "fig2_p_phi")
    # the mean curves as numbers
    for sw, label, masks in ((c4, "mu=0.4 literal", [(r, c4.select(contact__slip="literal", protocol__strain_rate=float(r))) for r in c4.rates()]),
                             (c0, "mu=0", [(r, c0.select(protocol__strain_rate=float(r))) for r in c0.rates()])):
        for r, mask in masks:
            m = mean_curve(sw, mask)
            if not m:
                continue
            cpu = float(np.nansum(sw.col["cpu_seconds"][mask]))
            for phi, p, se in zip(*m[:3]):
                tab.add("Fig. 2", f"p at phi = {phi:.4f}", label, float(r), float(p), float(se), m[3], cpu)


def phi_c_by_rate(sw, **eq):
    """Per rate: (rate, samples -> phi_c, cpu) with samples keyed by sample index."""
    out = []
    for r in sw.rates():
        mask = sw.select(protocol__strain_rate=float(r), **eq)
        out.append((float(r), dict(zip(sw.col["sample"][mask].tolist(), sw.col["phi_c_fit"][mask].tolist())),
                    float(np.nansum(sw.col["cpu_seconds"][mask]))))
    return out


def fig3(c0, c4, tab, d):
    base = {r: (s, cpu) for r, s, cpu in phi_c_by_rate(c0)}
    fig, (ax, ax0) = plt.subplots(2, 1, figsize=(WIDTH, 5.6), sharex=True, height_ratios=(2, 1),
                                  layout="constrained")
    laws = {}
    for slip, mk in zip(SLIPS, ("o", "^")):
        rows = []
        for r, s4, cpu4 in phi_c_by_rate(c4, contact__slip=slip):
            if r not in base:
                continue
            s0, cpu0 = base[r]
            common = sorted(set(s4) & set(s0))  # paired by sample: the same start (docs/sweep.md)
            diffs = [s4[k] - s0[k] for k in common]
            m, se, n = mean_se(diffs)
            rows.append((r, m, se, n, common, {k: s4[k] - s0[k] for k in common}))
            tab.add("Fig. 3", "phi_c(0.4) - phi_c(0)", f"slip {slip}", r, m, se, n, cpu4 + cpu0)
        if not rows:
            continue
        r_, m_, se_ = (np.array([x[i] for x in rows]) for i in range(3))
        ax.errorbar(r_, m_, yerr=se_, marker=mk, capsize=3, lw=0, elinewidth=1, color=COLOR[slip],
                    label=f"slip {slip}")
        # plateau - log law - plateau, crossovers by bootstrap over samples
        lx = np.log(r_)
        fit = plateau_log_plateau(lx, m_)
        law = weighted_line(lx, m_, se_)
        note = "log law over all rates (no plateau-log-plateau fit)"
        if fit is not None and ((lx > fit[0] + 1e-9) & (lx < fit[1] - 1e-9)).any():
            # the log law is the fit's middle piece: dphi_c = a + b ln rate from (x1, y1) to
            # (x2, y2); every constant's SE from a bootstrap over samples (pairs resampled)
            x1, x2, y1, y2, _ = fit
            slope = (y2 - y1) / (x2 - x1)
            rng = np.random.default_rng(12345)
            boots = []
            samples = sorted(set().union(*[set(x[5]) for x in rows]))
            for _ in range(200):
                pick = rng.choice(samples, size=len(samples), replace=True)
                yb = [np.nanmean([x[5][k] for k in pick if k in x[5]]) for x in rows]
                fb = plateau_log_plateau(lx, yb)
                if fb is not None:
                    bb = (fb[3] - fb[2]) / (fb[1] - fb[0])
                    boots.append((fb[0], fb[1], fb[2] - bb * fb[0], bb))
            boots = np.array(boots)
            # half the 16-84 % range: a few resamples put the breakpoints almost together,
            # which a standard deviation would let dominate
            errs = (np.subtract(*np.percentile(boots, [84, 16], axis=0)) / 2 if len(boots) > 2
                    else np.full(4, math.nan))
            law = (y1 - slope * x1, slope, errs[2], errs[3])
            note = "middle piece of the plateau-log-plateau fit, bootstrap SE (half the 16-84 % range)"
            # a breakpoint at an end of the rates run means that crossover lies beyond it
            for which, xv, err, end, beyond in (
                    ("eps_c (slow end of the log law)", x1, errs[0], lx.min(), "below the slowest rate run"),
                    ("eps_c' (fast end of the log law)", x2, errs[1], lx.max(), "above the fastest rate run")):
                if abs(xv - end) < 1e-9:
                    tab.add("Fig. 3", f"crossover rate {which}", f"slip {slip}", None, math.nan, math.nan,
                            len(samples), math.nan, "not resolved: " + beyond)
                else:
                    tab.add("Fig. 3", f"crossover rate {which}", f"slip {slip}", None, math.exp(xv),
                            math.exp(xv) * err, len(samples), math.nan,
                            "bootstrap SE of ln rate (half the 16-84 % range) times the rate")
                    ax.axvline(math.exp(xv), ls=":", lw=0.8, color=COLOR[slip])
            xs = np.geomspace(r_.min(), r_.max(), 200)
            ax.plot(xs, np.interp(np.log(xs), [lx.min(), x1, x2, lx.max()], [y1, y1, y2, y2]), lw=0.8,
                    color=COLOR[slip])
        else:
            for which in ("eps_c (slow end of the log law)", "eps_c' (fast end of the log law)"):
                tab.add("Fig. 3", f"crossover rate {which}", f"slip {slip}", None, math.nan, math.nan,
                        len(rows), math.nan, "not resolved: fewer than 4 rates, or no rate between the breakpoints")
            xs = np.geomspace(r_.min(), r_.max(), 50)
            ax.plot(xs, law[0] + law[1] * np.log(xs), lw=0.8, color=COLOR[slip])
        a, b, sa, sb = law
        laws[slip] = law
        tab.add("Fig. 3", "log law intercept a (dphi_c = a + b ln rate)", f"slip {slip}", None, a, sa, len(rows), math.nan, note)
        tab.add("Fig. 3", "log law slope b", f"slip {slip}", None, b, sb, len(rows), math.nan, note)
    ax.set_xscale("log")
    ax0.set_xlabel(c4.label(RATE))
    ax.set_ylabel(r"$\phi_c(\mu = 0.4) - \phi_c(\mu = 0)$")
    ax.legend(loc="best")
    panel(ax, "a")
    r0 = np.array(sorted(base))
    stats0 = [mean_se(list(base[r][0].values())) for r in r0]
    ax0.errorbar(r0, [s[0] for s in stats0], yerr=[s[1] for s in stats0], marker="s", ms=4, capsize=2, lw=0.8,
                 color="crimson")
    ax0.set_ylabel(r"$\phi_c(\mu = 0)$")
    ax0.locator_params(axis="y", nbins=4)
    panel(ax0, "b")
    log_ticks(ax0.xaxis)
    save(fig, d, "fig3_phi_c")
    for r, (m, se, n) in zip(r0, stats0):
        tab.add("Fig. 3", "phi_c(mu = 0)", "mu=0", float(r), m, se, n, base[r][1])
    # rate independence at mu = 0: the slope against ln rate
    a, b, sa, sb = weighted_line(np.log(r0), [s[0] for s in stats0], [s[1] for s in stats0])
    tab.add("Fig. 3", "slope of phi_c(mu = 0) against ln rate", "mu=0", None, b, sb, len(r0), math.nan,
            "0 within its SE means rate-independent")
    allp = [v for r in r0 for v in base[r][0].values()]
    m, se, n = mean_se(allp)
    tab.add("Fig. 3", "phi_c(mu = 0), every rate pooled", "mu=0", None, m, se, n,
            float(sum(base[r][1] for r in r0)), "paper: 0.842")


def by_rate(sw, key, **eq):
    out = []
    for r in sw.rates():
        mask = sw.select(protocol__strain_rate=float(r), **eq)
        m, se, n = mean_se(sw.col[key][mask])
        out.append((float(r), m, se, n, float(np.nansum(sw.col["cpu_seconds"][mask])), sw.col[key][mask]))
    return out


def fig4(mo, tab, d):
    fig, (axE, axN) = plt.subplots(2, 1, figsize=(WIDTH, 5.6), sharex=True, layout="constrained")
    for slip, mk in zip(SLIPS, ("o", "^")):
        for ax, key, sym in ((axE, "E", "E"), (axN, "nu", "nu")):
            rows = by_rate(mo, key, contact__slip=slip)
            rows = [x for x in rows if x[3] > 0]
            if not rows:
                continue
            r_, m_, se_ = (np.array([x[i] for x in rows]) for i in range(3))
            ax.errorbar(r_, m_, yerr=se_, marker=mk, capsize=3, lw=0, elinewidth=1, color=COLOR[slip],
                        label=f"slip {slip}")
            a, b, sa, sb = weighted_line(np.log(r_), m_, se_)
            xs = np.geomspace(r_.min(), r_.max(), 50)
            ax.plot(xs, a + b * np.log(xs), lw=0.8, color=COLOR[slip])
            for r, m, se, n, cpu, _ in rows:
                tab.add("Fig. 4", sym, f"slip {slip}", r, m, se, n, cpu)
            if key == "E":  # E = E0 - alpha_E ln rate
                tab.add("Fig. 4", "E0 (E = E0 - alpha_E ln rate)", f"slip {slip}", None, a, sa, len(rows), math.nan)
                tab.add("Fig. 4", "alpha_E", f"slip {slip}", None, -b, sb, len(rows), math.nan)
                hi, lo = int(np.nanargmax(m_)), int(np.nanargmin(m_))
                ratio = m_[hi] / m_[lo]
                rel = math.hypot(se_[hi] / m_[hi], se_[lo] / m_[lo])
                tab.add("Fig. 4", "E_max / E_min", f"slip {slip}", None, ratio, ratio * rel, len(rows),
                        float(sum(x[4] for x in rows)), f"E_max at {r_[hi]:.3g}, E_min at {r_[lo]:.3g}; paper: 1.54")
            else:  # nu = nu0 + alpha_nu ln rate
                tab.add("Fig. 4", "nu0 (nu = nu0 + alpha_nu ln rate)", f"slip {slip}", None, a, sa, len(rows), math.nan)
                tab.add("Fig. 4", "alpha_nu", f"slip {slip}", None, b, sb, len(rows), math.nan)
    axE.set_xscale("log")
    axE.set_ylabel(mo.label("E"))
    axN.set_ylabel(mo.label("nu"))
    axN.set_xlabel(mo.label(RATE))
    axE.legend(loc="best")
    log_ticks(axN.xaxis)
    save(fig, d, "fig4_moduli")


def fig5(mo, tab, d):
    fig, ax = plt.subplots(figsize=(WIDTH, 4.0), layout="constrained")
    for slip, mk in zip(SLIPS, ("o", "^")):
        rows = [x for x in by_rate(mo, "psi6", contact__slip=slip) if x[3] > 0]
        if not rows:
            continue
        ax.errorbar([x[0] for x in rows], [x[1] for x in rows], yerr=[x[2] for x in rows], marker=mk,
                    capsize=3, lw=0.8, color=COLOR[slip], label=f"slip {slip}")
        for r, m, se, n, cpu, _ in rows:
            tab.add("Fig. 5", "psi_6", f"slip {slip}", r, m, se, n, cpu)
    ax.set_xscale("log")
    ax.set_xlabel(mo.label(RATE))
    ax.set_ylabel(mo.label("psi6"))
    ax.legend(loc="best")
    log_ticks(ax.xaxis)
    save(fig, d, "fig5_psi6")


def error_vs_time(c0, mo, tab, d):
    """How the SE of phi_c(mu = 0) and of E shrinks with samples, against CPU time; and the
    samples (and time) the paper's resolution needs. Markers: the SE of the first n samples;
    lines: SD / sqrt(n) with the SD of all samples, out to the sample count that reaches
    the target (dotted)."""
    fig, axes = plt.subplots(1, 2, figsize=(WIDTH, 3.4), layout="constrained")
    panels = ((axes[0], c0, "phi_c_fit", "phi_c(mu=0)", r"$\phi_c(\mu = 0)$", TARGET_PHI_C_SE, False),
              (axes[1], mo, "E", "E (slip literal)", r"$E$ (slip literal)", TARGET_E_REL_SE, True))
    for (ax, sw, key, label, symbol, target, rel), letter in zip(panels, "ab"):
        for k, r in enumerate(sw.rates()):
            eq = {"protocol__strain_rate": float(r)}
            if key == "E":
                eq["contact__slip"] = "literal"
            mask = sw.select(**eq)
            order = np.argsort(sw.col["sample"][mask])
            v = sw.col[key][mask][order]
            cpu = sw.col["cpu_seconds"][mask][order]
            ok = np.isfinite(v)
            v, cpu = v[ok], cpu[ok]
            if len(v) < 2:
                continue
            color = f"C{k % 10}"
            ns = np.arange(2, len(v) + 1)
            se = np.array([v[:n].std(ddof=1) / math.sqrt(n) for n in ns])
            per = float(np.nanmean(cpu))
            ax.loglog(ns * per, se, "o", ms=3.5, color=color, label=rf"$\dot\varepsilon$ = {r:.2g}")
            sd = float(v.std(ddof=1))
            tgt = target * (abs(float(v.mean())) if rel else 1.0)
            need = max(2, math.ceil((sd / tgt) ** 2)) if sd > 0 else 2
            nn = np.arange(2, max(need, len(v)) + 1)
            ax.loglog(nn * per, sd / np.sqrt(nn), "-", lw=0.8, color=color)
            what = f"{100 * target:g} % of {label}" if rel else f"{target:g} of {label}"
            tab.add("Error vs run time", f"samples for SE {what}", label, float(r), float(need), math.nan,
                    len(v), float(need * per),
                    f"SD {sd:.3g} over {len(v)} samples, {per:.3g} CPU s each; CPU column: projected")
        if not rel:  # the relative target differs by rate: it is in the caption, not drawn
            ax.axhline(target, ls=":", color="k", lw=0.8, label=f"target SE {target:g}")
        ax.set_xlabel("CPU time of n samples [core-s]")
        ax.set_ylabel(f"standard error of {symbol}" + (" [$k_n$]" if key == "E" else ""))
        panel(ax, letter)
        log_ticks(ax.xaxis)
        ax.legend(loc="upper right", handlelength=1.0, labelspacing=0.25, borderaxespad=0.3)
    save(fig, d, "error_vs_time")


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = sys.argv[1]
    c0 = Sweep(os.path.join(d, "curves_mu0.h5"))
    c4 = Sweep(os.path.join(d, "curves_mu04.h5"))
    mo = Sweep(os.path.join(d, "moduli.h5"))
    for sw in (c0, c4, mo):
        if sw.pending or sw.failed:
            print(f"figures.py: {sw.path}: {sw.pending} tasks pending, {sw.failed} failed; "
                  f"drawing the {int(sw.ok.sum())} done", file=sys.stderr)
        if not sw.ok.any():
            fail(f"{sw.path}: no task finished")
    n = max(sw.n_particles for sw in (c0, c4, mo))
    profile = next((sw.profile for sw in (c0, c4, mo) if sw.profile), "")
    if n != PAPER_N or profile == "smoke":
        NOTE["text"] = (f"{profile} profile, " if profile else "") + f"N = {n}: not the paper's statistics"
    tab = Table()
    fig2(c0, c4, tab, d)
    fig3(c0, c4, tab, d)
    fig4(mo, tab, d)
    fig5(mo, tab, d)
    error_vs_time(c0, mo, tab, d)
    cpu = sum(float(np.nansum(sw.col["cpu_seconds"])) for sw in (c0, c4, mo))
    tab.add("Totals", "CPU time of every task", "all", None, cpu, math.nan,
            int(sum(sw.ok.sum() for sw in (c0, c4, mo))), cpu)
    tab.write(d)
    print(f"figures.py: wrote fig2_p_phi, fig3_phi_c, fig4_moduli, fig5_psi6, error_vs_time "
          f"(.png, .svg), results.csv, results.md in {d}")


if __name__ == "__main__":
    main()
