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

from aliasing.study.analysis import pareto_front  # noqa: E402
from aliasing.texture.colour_space import encode  # noqa: E402

__all__ = ["style", "colour_of", "save", "error_vs_distance", "heatmaps", "aliasing_vs_blur", "accuracy_vs_time",
           "storage_bars", "image_strip", "maps_figure", "pair_figure"]

#: Okabe & Ito (2008) colour-blind-safe palette, then grey for the reference.
PALETTE = ["#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*", "h", "<", ">"]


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


def marker_of(name, names):
    return MARKERS[names.index(name) % len(MARKERS)]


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
    """The rows at the first value of each of ``cols`` (perspective interpolation, the smallest
    number otherwise): the slice the figures show."""
    sel = np.ones(len(df), bool)
    for c in list(cols) + [c for c in ("subdivisions", "interpolation") if c in df.columns]:
        if c not in df.columns:
            continue
        first = "perspective" if c == "interpolation" and (df[c] == "perspective").any() else df[c].min()
        sel &= (df[c] == first).to_numpy()
    return df[sel]


def error_vs_distance(df, metric="aliasing_error"):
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
    axes[0][0].set_ylabel(metric.replace("_", " "))
    axes[0][-1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(f"{metric.replace('_', ' ')} against distance (rotation {base['rotation'].min():g}°)", y=1.03)
    return fig


def heatmaps(df, metric, cmap, centred=False):
    names = [n for n in filters_in(df) if n != "reference"]
    base = first_slice(df, ["rotation", "texture_size", "checks", "resolution"])
    dist = sorted(base["distance"].unique())
    obl = sorted(base["obliquity"].unique())
    vals = base[metric].to_numpy(float)
    lim = np.nanmax(np.abs(vals)) if centred else None
    vmin, vmax = (-lim, lim) if centred else (np.nanmin(vals), np.nanmax(vals))
    cols = min(4, len(names))
    rows = int(np.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.3 * rows), squeeze=False, constrained_layout=True)
    im = None
    for ax, n in zip(axes.ravel(), names):
        g = base[base["filter"] == n]
        grid = np.full((len(obl), len(dist)), np.nan)
        for _, r in g.iterrows():
            grid[obl.index(r["obliquity"]), dist.index(r["distance"])] = r[metric]
        im = ax.imshow(grid, cmap=cmap, vmin=vmin, vmax=vmax, origin="lower", aspect="auto")
        ax.set_title(n)
        ax.set_xticks(range(len(dist)), [f"{d:g}" for d in dist])
        ax.set_yticks(range(len(obl)), [f"{o:g}" for o in obl])
        ax.set_xlabel("distance")
        ax.set_ylabel("obliquity (°)")
        ax.grid(False)
        cm = plt.get_cmap(cmap)
        for (i, j), v in np.ndenumerate(grid):
            if np.isfinite(v):
                rgb = cm((v - vmin) / (vmax - vmin) if vmax > vmin else 0.5)[:3]
                light = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2] > 0.45
                ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=7, color="black" if light else "white")
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.colorbar(im, ax=axes, shrink=0.8, label=metric.replace("_", " "))
    return fig


def aliasing_vs_blur(df):
    names = [n for n in filters_in(df) if n != "reference"]
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    for n in names:
        g = df[df["filter"] == n]
        ax.scatter(g["blur"], g["aliasing_error"], s=18, alpha=0.75, color=colour_of(n, names), marker=marker_of(n, names), label=n)
    ax.axvline(0, color="#999", lw=0.8)
    ax.set_xlabel("blur (1 - gradient energy / reference's; < 0: extra, aliased detail)")
    ax.set_ylabel("aliasing error (RMS where under-sampled)")
    ax.set_title("the trade-off: aliasing against blur, every cell")
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5))
    return fig


def accuracy_vs_time(df, error="rmse", time="time_shade_s"):
    names = [n for n in filters_in(df) if n != "reference"]
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    means = df[df["filter"].isin(names)].groupby("filter")[[error, time]].mean()
    for n in names:
        g = df[df["filter"] == n]
        ax.scatter(g[time] * 1e3, g[error], s=10, alpha=0.25, color=colour_of(n, names), marker=marker_of(n, names))
        ax.scatter(means.loc[n, time] * 1e3, means.loc[n, error], s=70, color=colour_of(n, names), marker=marker_of(n, names),
                   edgecolor="black", linewidth=0.6, label=n, zorder=3)
    front = pareto_front(means[error].to_numpy(), means[time].to_numpy())
    pts = means.iloc[front]
    ax.plot(pts[time] * 1e3, pts[error], color="black", lw=1.2, ls="--", zorder=2, label="Pareto front (means)")
    ax.set_xscale("log")
    ax.set_xlabel("shading time per frame (ms, best of repeats)")
    ax.set_ylabel(f"{error} against the reference")
    ax.set_title("what accuracy costs in time (large: mean over scenarios)")
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5))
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


def image_strip(frames: dict, reference, crop):
    """Rows: each filter's crop (sRGB) and its signed difference to the reference (diverging)."""
    (r0, r1), (c0, c1) = crop
    names = list(frames)
    fig, axes = plt.subplots(2, len(names) + 1, figsize=(1.9 * (len(names) + 1), 4.0), squeeze=False)
    axes[0][0].imshow(_display(reference[r0:r1, c0:c1]), interpolation="nearest")
    axes[0][0].set_title("reference")
    axes[1][0].axis("off")
    im = None
    for k, n in enumerate(names, start=1):
        img = frames[n][r0:r1, c0:c1]
        axes[0][k].imshow(_display(img), interpolation="nearest")
        axes[0][k].set_title(n)
        d = (img - reference[r0:r1, c0:c1])[..., 0]
        im = axes[1][k].imshow(d, cmap="PuOr", vmin=-0.5, vmax=0.5, interpolation="nearest")
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
    axes[1][0].text(0.5, 0.5, "frame - reference\n(linear light)", ha="center", va="center", transform=axes[1][0].transAxes)
    fig.colorbar(im, ax=axes[1, 1:].tolist(), shrink=0.8, orientation="horizontal", fraction=0.08, pad=0.05)
    return fig


def maps_figure(maps: dict):
    """Per-pixel diagnostic maps (LOD, anisotropy, probes), each with its own colour bar."""
    fig, axes = plt.subplots(1, len(maps), figsize=(3.1 * len(maps), 3.0), squeeze=False)
    for ax, (title, (img, cmap)) in zip(axes[0], maps.items()):
        im = ax.imshow(img, cmap=cmap, interpolation="nearest")
        ax.set_title(title)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
        fig.colorbar(im, ax=ax, shrink=0.8)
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
