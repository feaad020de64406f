"""Report figures (matplotlib, Agg backend).  Each function writes one PNG.

Inputs are the aggregated table (list of dict rows, :mod:`pyetc.aggregate`)
or per-packing result files; figures are the ones of Lee, Yun & Choi (2015)
Figs. 4-7 and 10-12, plus the fit and the speed-against-error panel.
"""

from __future__ import annotations

import json
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .aggregate import characteristic_fraction, table_units  # noqa: E402
from .atomic import atomic_write  # noqa: E402


def _legend(ax, **kw):
    """A legend for the labelled lines of ``ax``; none on a panel without any (an empty
    panel says why in its text, and matplotlib warned 'No artists with labels found')."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _save(fig, path):
    # panels side by side with log axes: keep one panel's tick labels off the next
    fig.tight_layout()
    with atomic_write(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)


def _groups(rows, key="case"):
    """Rows by (case, engine), and by requested particle count where a case has several.

    Samples of one case at two particle counts (a ``rows:`` sweep) are no replicates
    of each other: they were averaged as if they were seeds. The label is then
    "case N<count>".
    """
    counts = {}
    for r in rows:
        counts.setdefault((r[key], r.get("engine", "")), set()).add(r.get("particles_requested"))
    out = {}
    for r in rows:
        g = (r[key], r.get("engine", ""))
        n = r.get("particles_requested")
        label = r[key] if len(counts[g]) == 1 else \
            f"{r[key]} N{int(float(n)) if _finite(n) else '?'}"
        out.setdefault((label, g[1]), []).append(r)
    return out


def case_labels(config):
    """The legend name of each case that gives one: ``cases.<name>.label`` of a sweep config."""
    return {name: str(c["label"]) for name, c in config.get("cases", {}).items()
            if isinstance(c, dict) and c.get("label") not in (None, "")}


def _name(group, rs, labels):
    """The legend name of a group of :func:`_groups`: its case's label where ``labels``
    (:func:`case_labels`) gives one, the case key otherwise; the particle count of a
    case run at several counts stays ("Case 1 N600")."""
    case = str(rs[0]["case"])
    label = (labels or {}).get(case)
    return f"{label}{group[len(case):]}" if label and group.startswith(case) else group


def _replicates(rows, xkey, ykey, by="F_nominal"):
    """Replicate statistics of ykey, and of xkey, over the rows sharing ``by``.

    Returns x mean, x sample SD, y mean, y sample SD and the replicate count n per
    value of ``by`` (sorted; rows whose ykey is not finite are left out). A sample SD
    needs n >= 2: with one replicate it is NaN (no error bar), not 0. ``xkey`` may
    differ from ``by``: V is measured per packing, so replicates of one F have
    different V, and grouping on V made each seed its own point with no spread.
    """
    def usable(r):
        return _finite(r.get(ykey)) and _finite(r.get(xkey)) and _finite(r.get(by))

    keys = sorted({round(float(r[by]), 6) for r in rows if usable(r)})
    out = {k: [] for k in ("xm", "xs", "ym", "ys", "n")}
    for k in keys:
        rs = [r for r in rows if usable(r) and round(float(r[by]), 6) == k]
        xs = np.array([float(r[xkey]) for r in rs])
        ys = np.array([float(r[ykey]) for r in rs])
        n = len(rs)
        out["xm"].append(xs.mean())
        out["xs"].append(xs.std(ddof=1) if n > 1 else np.nan)
        out["ym"].append(ys.mean())
        out["ys"].append(ys.std(ddof=1) if n > 1 else np.nan)
        out["n"].append(n)
    return tuple(np.array(out[k], dtype=float if k != "n" else int) for k in ("xm", "xs", "ym", "ys", "n"))


def _mean_spread(rows, xkey, ykey):
    """Mean and sample standard deviation (n - 1; NaN for one replicate) of ykey over
    the replicates sharing xkey (a nominal value: F)."""
    x, _, m, s, _ = _replicates(rows, xkey, ykey, by=xkey)
    return x, m, s


def unit_of(rows, key):
    """The unit of conductivity column ``key`` as the table records it: ``units`` for
    k_eff and k_planes, ``units_<variant>`` for a variant's (S/m for the electrical law).
    """
    units = table_units(rows, key)
    return units[0] if len(units) == 1 else " or ".join(units)


def _finite(v):
    try:
        return math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


def k_vs_fraction(rows, path, *, xkey="F_nominal", ykey="k_eff", xlabel="conductive fraction F",
                  title="network ETC", ylabel=None, labels=None):
    """k against F (or V) per size-ratio case, mean and replicate spread (Lee et al. Figs. 4-5).

    The y label names the column's unit as the table records it, unless ``ylabel``.
    ``labels``: case -> legend name (:func:`case_labels`); the returned table keeps the key.
    """
    ylabel = ylabel or f"{ykey} ({unit_of(rows, ykey)})"
    fig, ax = plt.subplots(figsize=(6, 4.2))
    table = []
    nmax = 0
    for (case, engine), rs in sorted(_groups(rows).items()):
        # replicates are the seeds of one nominal F, also when x is the measured V
        x, xs, m, s, n = _replicates(rs, xkey, ykey, by="F_nominal")
        if not x.size:
            continue
        nmax = max(nmax, int(n.max()))
        rd = np.nanmean([float(r["size_ratio"]) for r in rs])
        lab = f"{_name(case, rs, labels)} ({engine}, R_D {rd:.2g})"
        ax.errorbar(x, m, yerr=s, xerr=None if xkey == "F_nominal" else xs, marker="o",
                    capsize=3, label=lab)
        fch = characteristic_fraction(x, m)
        table.append({"case": case, "engine": engine, "characteristic_fraction": fch})
        if xkey == "F_nominal" and np.isfinite(fch):
            ax.axvline(fch, ls=":", lw=1, color=ax.lines[-1].get_color())
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title if nmax > 1 else f"{title} (one seed: no spread)")
    ax.grid(alpha=0.3)
    _legend(ax, fontsize=8)
    _save(fig, path)
    return table


def coordination_panel(rows, path, variant="adiabatic", conductive=None, labels=None):
    """Adiabatic-insulator k and the conductive phase's coordination within the effective
    zone (Fig. 7); ``conductive`` names its material (default: the best conductor), and
    ``labels`` the cases in the legends (:func:`case_labels`).

    ``variant`` is the network variant with the insulator adiabatic
    (:func:`pyetc.sweep.adiabatic_variant`); None when the sweep has none, and the
    left panel says so.
    """
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    cond = conductive
    if cond is None and rows:
        # from the material columns: a name with "_" made zzone_<a>_<b> ambiguous
        mats = [m for m in _materials(rows[0]) if f"zzone_{m}_{m}" in rows[0]]
        best = {m: max(float(r.get(f"k_{m}") or 0) for r in rows) for m in mats}
        cond = max(best, key=best.get) if best else None
    key = f"k_eff_{variant}" if variant else None
    for g, ((case, engine), rs) in enumerate(sorted(_groups(rows).items())):
        colour = f"C{g % 10}"                 # one colour per case, in both panels
        name = _name(case, rs, labels)
        if key and any(_finite(r.get(key)) for r in rs):
            x, m, s = _mean_spread(rs, "F_nominal", key)
            axs[0].errorbar(x, m, yerr=s, marker="o", capsize=3, color=colour,
                            label=f"{name} ({engine})")
        if cond:
            x, m, s = _mean_spread(rs, "F_nominal", f"zzone_{cond}_{cond}")
            axs[1].errorbar(x, m, yerr=s, marker="s", capsize=3, color=colour,
                            label=f"{name} ({engine}) zone")
            x, m, s = _mean_spread(rs, "F_nominal", f"z_{cond}_{cond}")
            axs[1].plot(x, m, ls="--", marker=".", color=colour, label=f"{name} ({engine}) direct")
    axs[0].set_xlabel("conductive fraction F")
    if key:
        axs[0].set_ylabel(f"k_eff, {variant} ({unit_of(rows, key)})")
    axs[0].set_title("insulator made adiabatic (Lee et al. Fig. 7a)")
    if not axs[0].lines:
        # say why the panel is empty rather than leave a blank axis under the caption
        why = (f"no results of network variant '{variant}'" if key else
               "no network variant with the insulator's conductivity 0")
        axs[0].text(0.5, 0.5, f"{why} in this sweep\n(network.variants in the config)",
                    ha="center", va="center", transform=axs[0].transAxes)
    axs[1].set_xlabel("conductive fraction F")
    axs[1].set_ylabel(f"Z {cond}-{cond}")
    axs[1].set_title("coordination of the conductive phase (Fig. 7b)")
    for a in axs:
        a.grid(alpha=0.3)
        _legend(a, fontsize=7)
    _save(fig, path)


def _materials(row):
    return [k[2:] for k in row if k.startswith("k_") and not k.startswith(("k_eff", "k_planes", "k_fluid"))]


def percolation_panel(rows, path, kkey="k_eff", labels=None):
    """Conductivity, connected conducting particles and threshold against F (Figs. 10-12).

    The particle count is that of the same network as ``kkey``: ``n_spanning_<v>`` for
    ``k_eff_<v>`` (a variant such as the adiabatic insulator), ``n_spanning`` for the
    main network.  ``kkey`` None: the sweep has no network of the conducting phase alone
    (no adiabatic-insulator variant, a thermal main network), and the panels say so.
    ``labels`` names the cases in the legends (:func:`case_labels`); the returned
    thresholds keep the case key.
    """
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    thresholds = []
    if kkey is None:
        for a in axs:
            a.text(0.5, 0.5, "no network of the conducting phase alone in this sweep\n"
                   "(a network variant with the insulator's conductivity 0)",
                   ha="center", va="center", transform=a.transAxes)
        rows = []
    else:
        nkey = "n_spanning" + kkey[len("k_eff"):] if kkey.startswith("k_eff") else "n_spanning"
    for (case, engine), rs in sorted(_groups(rows).items()):
        name = _name(case, rs, labels)
        x, m, s = _mean_spread(rs, "F_nominal", kkey)
        axs[0].errorbar(x, m, yerr=s, marker="o", capsize=3, label=f"{name} ({engine})")
        x2, n, ns = _mean_spread(rs, "F_nominal", nkey)
        axs[1].errorbar(x2, n, yerr=ns, marker="s", capsize=3, label=f"{name} ({engine})")
        pos = x[m > 0]
        thr = float(pos.min()) if pos.size else float("nan")
        thresholds.append({"case": case, "engine": engine, "threshold_F": thr})
        if np.isfinite(thr):
            axs[0].axvline(thr, ls=":", lw=1, color=axs[0].lines[-1].get_color() if axs[0].lines else "k")
    axs[0].set_xlabel("conductive fraction F")
    if kkey:
        axs[0].set_ylabel(f"{kkey} (network, {unit_of(rows, kkey)})")
    axs[0].set_title("conductivity and percolation threshold")
    axs[1].set_xlabel("conductive fraction F")
    axs[1].set_ylabel("particles in the spanning network")
    axs[1].set_title("connected conducting particles")
    for a in axs:
        a.grid(alpha=0.3)
        _legend(a, fontsize=7)
    _save(fig, path)
    return thresholds


def temperature_profile(packing, etc_h5, path, *, title=""):
    """Particle temperatures and the per-plane conductivity profile along the heat-flow
    axis of the result (Fig. 6; z unless the network ran along x or y)."""
    import h5py

    with h5py.File(etc_h5, "r") as f:
        T = f["temperature"][()]
        zs = f["plane_position"][()] if "plane_position" in f else None
        prof = f["plane_conductivity"][()] if "plane_conductivity" in f else None
        k_eff = float(f.attrs["k_eff"])
        summary = json.loads(f.attrs["summary"]) if "summary" in f.attrs else {}
        unit = str(f.attrs.get("units", "W/(m K)"))
    periodic = summary.get("boundary") == "periodic"
    axis = summary.get("axis") if summary.get("axis") in ("x", "y", "z") else "z"
    a = "xyz".index(axis)
    across = 0 if a != 0 else 2                      # the horizontal of the projection
    if T.ndim == 2:
        T = T[:, a]
    h = packing.positions[:, a]
    fig, axs = plt.subplots(1, 2, figsize=(10, 4.2))
    ok = np.isfinite(T)
    sc = axs[0].scatter(packing.positions[ok, across] * 1e3, h[ok] * 1e3, c=T[ok], s=8,
                        cmap="coolwarm")
    # a periodic result holds the field of a unit mean gradient (K or V per 1 K/m or
    # 1 V/m), not wall temperatures in degC, and measures no planes
    field = ("V" if unit == "S/m" else "T (K)") + " per unit mean gradient" if periodic else \
        ("V" if unit == "S/m" else "T (degC)")
    fig.colorbar(sc, ax=axs[0], label=field)
    axs[0].set_xlabel(f"{'xyz'[across]} (mm)")
    axs[0].set_ylabel(f"{axis} (mm)")
    axs[0].set_title("periodic cell: field of a unit mean gradient" if periodic
                     else "temperature of conducting particles")
    if periodic:
        axs[1].text(0.5, 0.5, f"periodic cell: no planes (k_eff = tr(k)/3 = {k_eff:.4g} {unit})",
                    ha="center", va="center", transform=axs[1].transAxes, fontsize=8)
    elif zs is not None:
        axs[1].plot(prof, zs * 1e3, marker=".")
        axs[1].axvline(k_eff, ls="--", color="k", label=f"k_eff (flux) {k_eff:.4g}")
        _legend(axs[1], fontsize=8)
    axs[1].set_xlabel(f"plane conductivity ({unit})")
    axs[1].set_ylabel(f"{axis} (mm)")
    axs[1].set_title(f"conductivity profile along the heat flow ({axis})")
    fig.suptitle(title, fontsize=9)
    for ax_ in axs:
        ax_.grid(alpha=0.3)
    _save(fig, path)


def fit_panel(fit_json, path):
    """Network k_eff against the fitted model, and the standardized residuals (flagged in red)."""
    with open(fit_json) as fh:
        fit = json.load(fh)
    if fit.get("status") == "failed":
        # the data could not be fitted (pyetc fit --record-failure): say why
        fig, ax = plt.subplots(figsize=(10, 4))
        ax.text(0.5, 0.5, f"{fit.get('model', 'the model')} could not be fitted:\n"
                f"{fit.get('error', '')}", ha="center", va="center", wrap=True,
                transform=ax.transAxes)
        ax.set_axis_off()
        _save(fig, path)
        return
    pts = fit["points"]
    obs = np.array([p["observed"] for p in pts], float)
    pred = np.array([p["predicted"] for p in pts], float)
    z = np.array([p["standardized"] for p in pts], float)
    flag = np.array([p["flagged"] for p in pts], bool)
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    axs[0].scatter(pred[~flag], obs[~flag], label="points")
    axs[0].scatter(pred[flag], obs[flag], color="r", label="flagged (model departs)")
    top = max(np.nanmax(obs), np.nanmax(pred)) * 1.05 if obs.size else 1.0
    axs[0].plot([0, top], [0, top], "k--", lw=1)
    settings = fit.get("settings") or {}
    target, unit = settings.get("target", "k_eff"), settings.get("units", "W/(m K)")
    axs[0].set_xlabel(f"{fit['model']} (fitted) ({unit})")
    axs[0].set_ylabel(f"network {target} ({unit})")
    # a few ticks: small conductivities written out in full run together
    from matplotlib.ticker import MaxNLocator

    axs[0].xaxis.set_major_locator(MaxNLocator(5))
    # a quantity the fit could not estimate is null in the JSON (NaN)
    from .atomic import json_number as num

    r2 = num(fit["r2"])
    pars = ", ".join(f"{k}={num(v):.3g}+/-{num(fit['stderr'][k]):.2g}"
                     for k, v in fit["params"].items())
    axs[0].set_title(f"{pars}; R^2={r2:.3f}", fontsize=9)
    _legend(axs[0], fontsize=7)
    axs[1].bar(np.arange(z.size), z, color=np.where(flag, "r", "C0"))
    axs[1].axhline(0, color="k", lw=1)
    axs[1].set_xticks(np.arange(z.size))
    axs[1].set_xticklabels([p["label"] for p in pts], rotation=90, fontsize=5)
    axs[1].set_ylabel("standardized residual")
    axs[1].set_title("residual per packing")
    for a in axs:
        a.grid(alpha=0.3)
    _save(fig, path)


def particle_count_deviation(rows):
    """Seed-mean k_eff deviation of each particle count from the largest one.

    Rows are the convergence study's samples (table rows). Seeds of one requested
    count are averaged (k_eff and the stage times) before the deviation is taken:
    measured against one seed at N_max, the other seeds' scatter read as an N effect.

    Returns
    -------
    points : list of dict
        Per count below the largest: ``particles``, ``seeds``, ``deviation``
        |<k>(N) - <k>(N_max)| / <k>(N_max), ``t_dem`` and ``t_network`` (s, means).
        Empty with fewer than two counts.
    n_max, n_ref : int
        The largest count and its number of seeds (None, 0 when empty).
    """
    per_n = {}
    for r in rows:
        n = r.get("particles_requested")
        n = n if _finite(n) else r.get("n_particles")
        if _finite(n) and _finite(r.get("k_eff")):
            per_n.setdefault(int(float(n)), []).append(r)
    if len(per_n) < 2:
        return [], None, 0

    def mean(rs, key):
        vals = [float(r[key]) for r in rs if _finite(r.get(key))]
        return float(np.mean(vals)) if vals else 0.0

    counts = sorted(per_n)
    ref = mean(per_n[counts[-1]], "k_eff")
    points = [{"particles": n, "seeds": len(per_n[n]),
               "deviation": abs(mean(per_n[n], "k_eff") - ref) / ref if ref else float("nan"),
               "t_dem": mean(per_n[n], "t_dem_engine"),
               "t_network": mean(per_n[n], "t_network_solve") + mean(per_n[n], "t_network_build")}
              for n in counts[:-1]]
    return points, counts[-1], len(per_n[counts[-1]])


def speed_error_panel(conv_jsons, n_rows, path):
    """Time per stage against k_eff deviation: solver settings, and particle counts."""
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    # colour by solver, marker by particle count, line by stopping test
    colours = {"direct": "C0", "amg": "C1", "amg-sa": "C5", "jacobi": "C2", "gauss-seidel": "C3"}
    markers = "o^sDv<>"
    studies = []
    for cj in conv_jsons:
        with open(cj) as fh:
            studies.append(json.load(fh))
    # one marker per particle count: the seeds of one count share it (a marker per
    # file gave each seed its own, against the caption); one legend entry per series
    marker_of = {n: markers[k % len(markers)]
                 for k, n in enumerate(sorted({c["n_particles"] for c in studies}))}
    labelled = set()
    for c in studies:
        by = {}
        for r in c["rows"]:
            if _finite(r["rel_error"]):
                # one series per solver and stopping test, in the order of its tolerance:
                # residual (rtol) solid, flux balance (ktol) dashed
                stop, tol = ("ktol", r["ktol"]) if r.get("ktol") else ("rtol", r["rtol"])
                by.setdefault((r["solver"], stop), []).append(
                    (-float(tol), r["time"], max(r["rel_error"], 1e-16)))
        for (solver, stop), pts in sorted(by.items()):
            _, t, e = zip(*sorted(pts))
            label = f"{solver}{' ktol' if stop == 'ktol' else ''} (N={c['n_particles']})"
            axs[0].loglog(t, e, marker=marker_of[c["n_particles"]],
                          ls="-" if stop == "rtol" else "--", color=colours.get(solver, "C7"),
                          label="_" + label if label in labelled else label)
            labelled.add(label)
    axs[0].set_xlabel("solve time (s)")
    axs[0].set_ylabel("|k_eff - k_ref| / k_ref")
    axs[0].set_title("solvers: speed against error")
    # a config without a convergence study left both panels blank, or the right one
    # saying "one particle count only": the panels say why they are empty
    no_study = not conv_jsons and not n_rows
    none = "no convergence study in this config\n(convergence: in the config)"
    if not axs[0].lines:
        why = none if no_study else "no solve with a finite error in the convergence study"
        axs[0].text(0.5, 0.5, why, ha="center", va="center", transform=axs[0].transAxes)
    points, n_max, n_ref = particle_count_deviation(n_rows or ())
    if not points:
        axs[1].text(0.5, 0.5, none if no_study else "one particle count only: nothing to compare\n"
                    "(convergence.particles in the config)", ha="center", va="center",
                    transform=axs[1].transAxes)
    else:
        e = [p["deviation"] for p in points]
        for stage in ("DEM", "network"):
            t = [p[f"t_{stage.lower()}"] for p in points]
            axs[1].loglog(t, np.maximum(e, 1e-6), marker="o", label=stage)
            for ti, ei, p in zip(t, e, points):
                axs[1].annotate(f"N={p['particles']} ({p['seeds']} seed{'s' * (p['seeds'] > 1)})",
                                (ti, max(ei, 1e-6)), fontsize=7)
        axs[1].set_title(f"particle count: deviation from N={n_max} (mean of {n_ref} seed(s))")
    axs[1].set_xlabel("time per stage (s)")
    axs[1].set_ylabel("|k_eff(N) - k_eff(N_max)| / k_eff(N_max)")
    for a in axs:
        a.grid(alpha=0.3, which="both")
        _legend(a, fontsize=7)
    _save(fig, path)


def rose_panel(packing, path, *, title=""):
    """Contact-angle histogram against the isotropic expectation (isotropy check)."""
    from .metrics import contact_angle_histogram, fabric_tensor

    c = packing.contacts
    b = c.branch[c.overlap > 0]
    fig = plt.figure(figsize=(10, 4))
    ax = fig.add_subplot(1, 2, 1)
    for axis, name in ((0, "x"), (1, "y"), (2, "z")):
        edges, counts, expected = contact_angle_histogram(b, axis=axis)
        mid = 0.5 * (edges[1:] + edges[:-1])
        ax.plot(np.degrees(mid), counts / expected, marker=".", label=f"from {name}")
    ax.axhline(1, color="k", lw=1)
    ax.set_xlabel("contact angle from axis (deg)")
    ax.set_ylabel("count / isotropic expectation")
    F, dev = fabric_tensor(b)
    ax.set_title(f"fabric deviator {dev:.3f}")
    _legend(ax, fontsize=8)
    ax.grid(alpha=0.3)
    ax2 = fig.add_subplot(1, 2, 2, projection="polar")
    nrm = b / np.linalg.norm(b, axis=1)[:, None]
    phi = np.arctan2(nrm[:, 1], nrm[:, 0])
    phi = np.concatenate([phi, phi + np.pi])
    counts, edges = np.histogram(np.mod(phi, 2 * np.pi), bins=36, range=(0, 2 * np.pi))
    ax2.bar(edges[:-1], counts, width=edges[1] - edges[0], align="edge", alpha=0.7)
    ax2.set_title("rose diagram of contact normals (x-y)")
    fig.suptitle(title, fontsize=9)
    _save(fig, path)


#: analytic predictions drawn against the network, table column -> label
MODEL_COLUMNS = {
    "pc_contact_list": "parallel-column, contact list (affine)",
    "pc_closed_form": "parallel-column, closed form",
    "pc_series_parallel": "series-parallel estimate",
    "pc_stress_hertz": "parallel-column, stress-controlled Hertz",
}


def models_panel(rows, path, ykey="k_eff", labels=None):
    """Network k_eff (column ``ykey``, ideally a solid-only law) against the analytic models,
    one panel per case, titled with its label where ``labels`` gives one (:func:`case_labels`)."""
    groups = sorted(_groups(rows).items())
    fig, axs = plt.subplots(1, max(len(groups), 1), figsize=(4.2 * max(len(groups), 1), 4),
                            squeeze=False)
    unit = unit_of(rows, ykey)
    for ax, ((case, engine), rs) in zip(axs[0], groups):
        x, m, s = _mean_spread(rs, "F_nominal", ykey)
        ax.errorbar(x, m, yerr=s, marker="o", color="k", capsize=3, label=f"network ({ykey})")
        # the models predict thermal conductivities: not drawn on an electrical network's axis
        for col, lab in (MODEL_COLUMNS.items() if unit == "W/(m K)" else ()):
            if any(_finite(r.get(col)) for r in rs):
                x2, m2, _ = _mean_spread(rs, "F_nominal", col)
                ax.plot(x2, m2, marker=".", ls="--", label=lab)
        if unit != "W/(m K)":
            ax.text(0.5, 0.05, f"{ykey} is in {unit}: the thermal models are not drawn",
                    ha="center", transform=ax.transAxes, fontsize=7)
        zero = int(np.sum(m <= 0))
        if zero:
            # k = 0 (no spanning path) has no place on a log axis: say so, not vanish
            ax.text(0.5, 0.12, f"{zero} F value(s) with network k = 0 (no spanning path) "
                    "not drawn", ha="center", transform=ax.transAxes, fontsize=7)
        ax.set_yscale("log")
        ax.set_xlabel("conductive fraction F")
        ax.set_ylabel(f"k ({unit})")
        ax.set_title(f"{_name(case, rs, labels)} ({engine})")
        ax.grid(alpha=0.3, which="both")
        _legend(ax, fontsize=6)
    _save(fig, path)
