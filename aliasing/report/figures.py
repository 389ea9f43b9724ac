"""Figures of a study's results (matplotlib, Agg), in one style and a colour-blind-safe palette.

Every figure function returns a matplotlib Figure; `save` writes it as PNG and SVG and returns the
PNG bytes for embedding.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from aliasing.texture.colour_space import encode  # noqa: E402

__all__ = ["style", "colour_of", "save", "error_vs_distance", "heatmaps", "aliasing_vs_blur", "accuracy_vs_time",
           "storage_bars", "showcase_frames", "image_strip", "maps_figure", "pair_figure"]

#: Okabe & Ito (2008) colour-blind-safe palette, then grey for the reference.
PALETTE = ["#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000",
           "#882255", "#44AA99", "#999933", "#AA4499"]  # Okabe-Ito, then Paul Tol's muted (colour-blind safe) past eight methods
MARKERS = ["o", "s", "^", "D", "v", "<", ">", "p", "d", "H"]  # our filters; peers take FAMILY_MARKERS
#: Errors below this are drawn at it on log axes (an exact method's 0 has no logarithm).
ERROR_FLOOR = 1e-3


def method_rank(name: str) -> int:
    """Where a method sorts in tables and legends: the registry's order of filters (built-in
    ones in their documented order, then plug-ins), the reference last."""
    from aliasing.render import method_names

    order = method_names()
    return order.index(name) if name in order else len(order)


def style():
    plt.rcParams.update({
        "figure.dpi": 110, "savefig.dpi": 110, "font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10,
        "axes.grid": True, "grid.alpha": 0.3, "axes.spines.top": False, "axes.spines.right": False,
        "legend.fontsize": 8, "legend.frameon": False, "svg.fonttype": "none",
    })


def filters_in(df):
    """The table's filter labels in `method_rank` order (of their methods)."""
    names = list(dict.fromkeys(df["filter"]))
    methods = dict(zip(df["filter"], df["method"])) if "method" in df.columns else {}
    return sorted(names, key=lambda n: (method_rank(methods.get(n, n)), n))


def colour_of(name, names):
    if name == "reference":
        return "#777777"
    i = [n for n in names if n != "reference"].index(name)
    return PALETTE[i % len(PALETTE)]


#: Peers (``family:mode``) get one marker per family, so a renderer's modes read as one family
#: beside our filters' markers; colours still tell the modes apart.
FAMILY_MARKERS = ("X", "P", "*", "h", "8")


def marker_of(name, names):
    if ":" in name:
        families = list(dict.fromkeys(n.split(":", 1)[0] for n in names if ":" in n))
        return FAMILY_MARKERS[families.index(name.split(":", 1)[0]) % len(FAMILY_MARKERS)]
    ours = [n for n in names if ":" not in n]
    return MARKERS[ours.index(name) % len(MARKERS)] if name in ours else MARKERS[0]


def save(fig, stem) -> bytes:
    """Write ``stem``.png and ``stem``.svg; return the PNG bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    png = buf.getvalue()
    stem.with_suffix(".png").write_bytes(png)
    fig.savefig(stem.with_suffix(".svg"), format="svg", bbox_inches="tight")
    plt.close(fig)
    return png


def first_slice(df, cols):
    """The rows at the first value of each of ``cols`` and of the subdivisions and interpolation
    axes (perspective interpolation, the smallest number otherwise), each taken within the rows the
    ones before it left: the slice the figures show. Where ``cols`` name texture_size or checks,
    the texture axis is sliced first, to the checker where there is one (a fixed texture's rows
    carry texture_size 0)."""
    from aliasing.study.spec import CHECKER

    pref = {"texture": CHECKER, "interpolation": "perspective"}
    out = df
    lead = ["texture"] if {"texture_size", "checks"} & set(cols) else []
    for c in lead + list(cols) + ["subdivisions", "interpolation"]:
        if c not in out.columns or not len(out):
            continue
        first = pref[c] if c in pref and (out[c] == pref[c]).any() else (sorted(out[c].dropna().unique())[:1] or [None])[0]
        out = out[out[c] == first]
    return out


def error_vs_distance(df, metric="aliasing_error"):
    """``metric`` against distance per method, one panel per obliquity; a panel says at which
    distances the metric is undefined (no line point there, not a 0)."""
    from aliasing.study.analysis import undefined_why

    names = filters_in(df)
    base = first_slice(df, ["rotation", "texture_size", "checks", "resolution"])
    obl = sorted(base["obliquity"].unique())
    fig, axes = plt.subplots(1, len(obl), figsize=(3.2 * len(obl), 3.0), sharey=True, squeeze=False)
    for ax, o in zip(axes[0], obl):
        sub = base[base["obliquity"] == o]
        for n in names:
            g = sub[sub["filter"] == n].sort_values("distance")
            ax.plot(g["distance"], g[metric], marker=marker_of(n, names), color=colour_of(n, names), label=n, lw=1.4, ms=4)
        ax.set_xscale("log")
        ax.set_xticks(sorted(sub["distance"].unique()), [f"{d:g}" for d in sorted(sub["distance"].unique())])
        ax.minorticks_off()
        ax.set_title(f"obliquity {o:g}°")
        ax.set_xlabel("viewing distance")
        empty = sub.groupby("distance")[metric].apply(lambda v: not np.isfinite(v.to_numpy(float)).any())
        gone = [d for d, e in empty.items() if e]
        if gone:
            import textwrap

            why = {undefined_why(x, metric) for x in sub[sub["distance"].isin(gone)].get("notes", [])} - {None}
            why = "\n".join(textwrap.fill(w, 34) for w in sorted(why)) or "not measured"
            ax.text(0.03, 0.97, f"n/a at distance {', '.join(f'{d:g}' for d in gone)}:\n{why}",
                    transform=ax.transAxes, ha="left", va="top", fontsize=7, color="#444",
                    bbox={"facecolor": "#f2f2f2", "edgecolor": "#9a9a9a", "boxstyle": "square,pad=0.3"})
    axes[0][0].set_ylabel(metric.replace("_", " "))
    axes[0][-1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(f"{metric.replace('_', ' ')} against distance (rotation {base['rotation'].min():g}°)", y=1.03)
    return fig


def _why_grid(base, metric, obl, dist):
    """{(i, j): why} of the heatmap cells whose ``metric`` is undefined (the rows' notes)."""
    from aliasing.study.analysis import undefined_why

    out = {}
    if "notes" not in base.columns:
        return out
    for _, r in base.iterrows():
        why = undefined_why(r["notes"], metric)
        if why:
            out[(obl.index(r["obliquity"]), dist.index(r["distance"]))] = why
    return out


def _hatch(ax, i, j):
    """Mark heatmap cell (row i, column j) as undefined: hatched, "n/a", never a colour of the scale."""
    from matplotlib.patches import Rectangle

    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="#f2f2f2", edgecolor="#9a9a9a", hatch="///", lw=0, zorder=2))
    ax.text(j, i, "n/a", ha="center", va="center", fontsize=7, color="#444", zorder=3)


def heatmaps(df, metric, cmap, centred=False, vmin=None):
    """One heatmap per method of ``metric`` over distance x obliquity (the first slice of the
    other axes); undefined cells (NaN: nothing to measure) are hatched "n/a" and the figure's
    footnote says why (from the rows' notes). ``vmin``: the scale's low end (default the least
    value; a measure bounded below, such as blur's 0, reads against its bound)."""
    names = [n for n in filters_in(df) if n != "reference"]
    base = first_slice(df, ["rotation", "texture_size", "checks", "resolution"])
    base = base[base["filter"].isin(names)]
    dist = sorted(base["distance"].unique())
    obl = sorted(base["obliquity"].unique())
    vals = base[metric].to_numpy(float)
    vals = vals[np.isfinite(vals)]
    if not len(vals):
        vals = np.zeros(1)
    lim = float(np.max(np.abs(vals))) or 1.0 if centred else None
    vmin, vmax = (-lim, lim) if centred else (float(vals.min()) if vmin is None else float(vmin), float(vals.max()))
    cols = min(4, len(names))
    rows = int(np.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.3 * rows + 0.3), squeeze=False, constrained_layout=True)
    im = None
    whys = set()
    cm = plt.get_cmap(cmap)
    for ax, n in zip(axes.ravel(), names):
        g = base[base["filter"] == n]
        grid = np.full((len(obl), len(dist)), np.nan)
        for _, r in g.iterrows():
            grid[obl.index(r["obliquity"]), dist.index(r["distance"])] = r[metric]
        why = _why_grid(g, metric, obl, dist)
        im = ax.imshow(grid, cmap=cmap, vmin=vmin, vmax=vmax, origin="lower", aspect="auto")
        ax.set_title(n)
        ax.set_xticks(range(len(dist)), [f"{d:g}" for d in dist])
        ax.set_yticks(range(len(obl)), [f"{o:g}" for o in obl])
        ax.set_xlabel("distance")
        ax.set_ylabel("obliquity (°)")
        ax.grid(False)
        for (i, j), v in np.ndenumerate(grid):
            if np.isfinite(v):
                rgb = cm((v - vmin) / (vmax - vmin) if vmax > vmin else 0.5)[:3]
                light = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2] > 0.45
                ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=7, color="black" if light else "white")
            else:
                _hatch(ax, i, j)
                whys.add(why.get((i, j), "not measured (no row, or NaN without a note)"))
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.colorbar(im, ax=axes, shrink=0.8, label=metric.replace("_", " "))
    if whys:
        fig.text(0.0, 0.0, "hatched n/a: undefined, nothing to measure: " + "; ".join(sorted(whys)), ha="left", va="top", fontsize=8.5,
                 color="#333")
    return fig


def aliasing_vs_blur(df):
    names = [n for n in filters_in(df) if n != "reference"]
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    for n in names:
        g = df[df["filter"] == n]
        ax.scatter(g["blur"], g["aliasing_error"], s=18, alpha=0.75, color=colour_of(n, names), marker=marker_of(n, names), label=n)
    ax.axvline(0, color="#999", lw=0.8)
    ax.set_xlabel("blur: share of the reference's detail the frame lacks\n(gradient energy, band by band up to Nyquist)")
    ax.set_ylabel("aliasing error (RMS where under-sampled)")
    ax.set_title("the trade-off: aliasing against blur, every cell")
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5))
    return fig


def accuracy_vs_time(df, errors=("aliasing_error", "rmse"), time="time_shade_s"):
    """Mean error against mean shading time per method, one column per viewing regime
    (`aliasing.study.analysis.REGIMES`) and one for every scenario, one row per error; the dashed
    line joins the Pareto front of the means, whose members are labelled. Each method's cells of
    the regime are drawn faint behind its mean."""
    from aliasing.study.analysis import regime_fronts, regime_of

    names = [n for n in filters_in(df) if n != "reference"]
    d = df[df["filter"].isin(names)]
    errors = [e for e in errors if e in d.columns]
    recs = regime_fronts(d, errors, time, include_all=True)
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    fig, axes = plt.subplots(len(errors), len(recs), figsize=(3.3 * len(recs) + 1.6, 2.9 * len(errors)), squeeze=False, sharex=True)
    fig.subplots_adjust(left=0.07, right=0.86, bottom=0.12, top=0.9, wspace=0.28, hspace=0.18)
    reg = d["obliquity"].map(regime_of)
    t_all = d[time].to_numpy(float) * 1e3
    t_all = t_all[np.isfinite(t_all) & (t_all > 0)]
    for j, rec in enumerate(recs):
        cells = d if rec["regime"] == "all scenarios" else d[reg == rec["regime"]]
        for i, e in enumerate(errors):
            ax = axes[i][j]
            m, t = rec["means"][e].clip(lower=ERROR_FLOOR), rec["time"]
            for n in names:
                g = cells[cells["filter"] == n]
                ax.scatter(g[time] * 1e3, g[e].clip(lower=ERROR_FLOOR), s=7, alpha=0.18, color=colour_of(n, names), marker=marker_of(n, names),
                           linewidths=0)
                if np.isfinite(m.get(n, np.nan)) and np.isfinite(t.get(n, np.nan)):
                    ax.scatter(t[n] * 1e3, m[n], s=55, color=colour_of(n, names), marker=marker_of(n, names), edgecolor="black",
                               linewidth=0.6, label=n if (i, j) == (0, len(recs) - 1) else None, zorder=3)
            front = rec["fronts"].get(e, [])
            if front:
                ax.plot([t[n] * 1e3 for n in front], [m[n] for n in front], color="black", lw=1.1, ls="--", zorder=2)
                for k, n in enumerate(front):  # labels alternate above and below the front, neighbours crowd
                    ax.annotate(n, (t[n] * 1e3, m[n]), textcoords="offset points", xytext=(5, 3) if k % 2 else (-4, -9), fontsize=6.5,
                                color="#222", ha="left" if k % 2 else "right")
            ys = cells[e].to_numpy(float)
            ys = np.maximum(ys[np.isfinite(ys)], ERROR_FLOOR)
            if not np.isfinite(rec["means"][e].to_numpy(float)).any():
                ax.text(0.5, 0.5, f"n/a: {e.replace('_', ' ')} undefined\nin every scenario here", ha="center", va="center",
                        transform=ax.transAxes, fontsize=8, color="#444")
            ax.set_xscale("log")
            ax.set_yscale("log")
            # explicit limits: a panel with nothing defined has no data to scale a log axis by
            ax.set_ylim(*((ys.min() / 1.5, ys.max() * 1.5) if len(ys) else (ERROR_FLOOR, 1.0)))
            for axis in (ax.xaxis, ax.yaxis):  # a few labelled decades, no minor ticks (they cost most of the drawing)
                axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0), numticks=6))
                axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
                axis.set_minor_locator(NullLocator())
            if i == 0:
                obl = ", ".join(f"{o:g}°" for o in rec["obliquities"])
                ax.set_title(f"{rec['regime']} ({obl})")
            if i == len(errors) - 1:
                ax.set_xlabel("shading time per frame (ms)")
            if j == 0:
                ax.set_ylabel(f"mean {e.replace('_', ' ')} (log)")
    if len(t_all):
        axes[0][0].set_xlim(t_all.min() / 1.4, t_all.max() * 1.4)
    handles, labels = axes[0][-1].get_legend_handles_labels()
    from matplotlib.lines import Line2D

    handles.append(Line2D([], [], color="black", lw=1.1, ls="--"))
    labels.append("Pareto front of the means")
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(0.865, 0.5))
    return fig


def storage_bars(df):
    names = [n for n in filters_in(df) if n != "reference"]
    ratios = df.groupby("filter")["storage_ratio"].mean().reindex(names)
    fig, ax = plt.subplots(figsize=(6.0, 3.2))
    ax.bar(range(len(names)), ratios.to_numpy(), color=[colour_of(n, names) for n in names])
    for i, v in enumerate(ratios.to_numpy()):
        ax.text(i, v + 0.05, f"{v:.3f}", ha="center", fontsize=8)
    for y, label in ((1.0, "1"), (4 / 3, "4/3 (MIP)"), (4.0, "4 (RIP)")):
        ax.axhline(y, color="#555", lw=0.8, ls=":")
        ax.text(len(names) - 0.35, y, label, va="center", ha="left", fontsize=8, color="#333")
    ax.set_xlim(-0.6, len(names) + 0.9)
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right")
    ax.set_ylabel("bytes / base texture bytes")
    ax.set_title("storage, measured from the arrays, beside the closed forms")
    return fig


def _display(img):
    return np.clip(encode(np.clip(img, 0, 1), "srgb"), 0, 1)


def _draw_box(ax, box, origin=(0, 0), **kw):
    from matplotlib.patches import Rectangle

    r0, r1, c0, c1 = box
    ax.add_patch(Rectangle((c0 - origin[1] - 0.5, r0 - origin[0] - 0.5), c1 - c0, r1 - r0, fill=False, lw=kw.get("lw", 1.6),
                           edgecolor=kw.get("color", "#E69F00"), zorder=4))


def _bare(ax):
    ax.set_xticks([])
    ax.set_yticks([])
    ax.grid(False)


def showcase_frames(show, errors: dict, metric: str = "aliasing_error", cols: int = 3):
    """The showcase's full frames (the reference first), cut to the covered region, each with the
    crop's box and, in its title, the method's ``metric`` in this scenario from the results table."""
    from aliasing.report.showcase import shown_extent

    r0, r1, c0, c1 = shown_extent(show.mask)
    panels = [("reference", show.reference)] + list(show.frames.items())
    rows = int(np.ceil(len(panels) / cols))
    aspect = (r1 - r0) / max(1, c1 - c0)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.2 * aspect * rows + 0.45 * rows), squeeze=False, constrained_layout=True)
    for ax, (n, img) in zip(axes.ravel(), panels):
        ax.imshow(_display(img[r0:r1, c0:c1]), interpolation="nearest")
        _draw_box(ax, show.box, (r0, c0))
        v = errors.get(n)
        sub = "" if n == "reference" else (f"{metric.replace('_', ' ')} {v:.3f}" if v is not None and np.isfinite(v) else
                                           f"{metric.replace('_', ' ')} n/a")
        ax.set_title(f"{n}\n{sub}" if sub else f"{n}\n(ground truth)", fontsize=9)
        _bare(ax)
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    return fig


def image_strip(show, rows, cols: int = 3, panel_in: float = 3.7):
    """The crop across the reference and every method (zoomed, pixels kept square), then one row
    per `aliasing.report.showcase.StripRow` (the difference maps first); methods wrap into groups
    of ``cols`` columns, laid out in inches so that no space is lost around the square pixels. A
    method's title gives its RMS error over the crop's covered pixels."""
    from matplotlib import colors as mcolors

    panels = ["reference"] + list(show.frames)
    groups = [panels[k:k + cols] for k in range(0, len(panels), cols)]
    r0, r1, c0, c1 = show.box
    pw = panel_in
    ph = pw * (r1 - r0) / max(1, c1 - c0)
    left, gap, title, cbar = 0.45, 0.08, 0.42, 0.95
    ncols = min(cols, len(panels))
    group_h = title + ph + len(rows) * (gap + ph) + 0.2
    width, height = left + ncols * (pw + gap) + cbar, group_h * len(groups)
    fig = plt.figure(figsize=(width, height))

    def axes_at(gi, ri, k):
        y = height - gi * group_h - title - ph - ri * (gap + ph)
        return fig.add_axes([(left + k * (pw + gap)) / width, y / height, pw / width, ph / height])

    m = show.crop(show.mask)
    ref = show.crop(show.reference)
    bars = {}
    for gi, group in enumerate(groups):
        for k, n in enumerate(group):
            ax = axes_at(gi, 0, k)
            _bare(ax)
            img = ref if n == "reference" else show.crop(show.frames[n])
            ax.imshow(_display(img), interpolation="nearest", aspect="auto")
            if n == "reference":
                ax.set_title("reference\n(ground truth)", fontsize=9)
            else:
                d = (img - ref)[m]
                rms = float(np.sqrt(np.mean(d * d))) if d.size else float("nan")
                ax.set_title(f"{n}\ncrop RMS error {rms:.3f}", fontsize=9)
            if k == 0:
                ax.set_ylabel("crop (zoomed)", fontsize=8)
            for ri, row in enumerate(rows, start=1):
                ax = axes_at(gi, ri, k)
                _bare(ax)
                if k == 0:
                    ax.set_ylabel(row.title, fontsize=7.5)
                pm = row.maps.get(n)
                if pm is None:
                    for sp in ax.spines.values():
                        sp.set_visible(False)
                    continue
                im = ax.imshow(show.crop(pm.image), cmap=pm.cmap, norm=mcolors.Normalize(pm.vmin, pm.vmax), interpolation="nearest",
                               aspect="auto")
                bars.setdefault(ri, (im, gi))
    for ri, (im, gi) in bars.items():  # one colour bar per row kind, beside its first group
        y = height - gi * group_h - title - ph - (ri) * (gap + ph)
        cax = fig.add_axes([(left + ncols * (pw + gap) + 0.1) / width, y / height, 0.14 / width, ph / height])
        fig.colorbar(im, cax=cax, label=rows[ri - 1].label)
    return fig


def maps_figure(maps: dict, box=None, mask=None):
    """Per-pixel diagnostic maps (LOD, anisotropy, probes), each with its own colour bar, cut to
    the covered region (``mask``) with the showcase's crop ``box`` drawn."""
    from aliasing.report.showcase import shown_extent

    r0, r1, c0, c1 = shown_extent(mask) if mask is not None else (0, None, 0, None)
    cols = min(3, len(maps))
    rows = int(np.ceil(len(maps) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.9 * rows), squeeze=False, constrained_layout=True)
    for ax, (title, (img, cmap)) in zip(axes.ravel(), maps.items()):
        im = ax.imshow(img[r0:r1, c0:c1], cmap=cmap, interpolation="nearest")
        if box is not None:
            _draw_box(ax, box, (r0, c0), color="#D55E00")
        ax.set_title(title)
        _bare(ax)
        fig.colorbar(im, ax=ax, shrink=0.8)
    for ax in axes.ravel()[len(maps):]:
        ax.axis("off")
    return fig


def pair_figure(images: dict, suptitle: str):
    fig, axes = plt.subplots(1, len(images), figsize=(3.0 * len(images), 3.5), squeeze=False, constrained_layout=True)
    for ax, (title, img) in zip(axes[0], images.items()):
        ax.imshow(_display(img), interpolation="nearest")
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
    fig.suptitle(suptitle)
    return fig
