"""Plots of DAVIS scores (matplotlib, Agg): J over time in the video (paper Fig. 5) and per attribute (Fig. 6).

`results` is what evaluation.davis.score_results returns (needs "per_frame"); several methods go on one figure
as {method_name: results}. Attributes are read by `vidcolor.io.davis.read_attributes`. Also the failure analysis'
scatter (paper Fig. 8, `plot_failures`) and the bars of a table of runs (`plot_table`: a sweep, the any-features
table). Figures are written atomically as PNG.
"""

# Function-local imports: matplotlib only when a plot is drawn.

from __future__ import annotations

import os

import numpy as np

from vidcolor.io.atomic import atomic_path
from vidcolor.io.davis import Attributes


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def curve_over_time(results: dict, measure: str = "J", normalized: bool = False, num_points: int = 50):
    """(x, y): the measure averaged over objects at each scored frame index (1, 2, ...) up to the median length.

    `normalized=True` instead resamples every object's curve (linear interpolation) onto `num_points` points of
    normalized time in [0, 1], so every video counts at every point.
    """
    curves = [np.asarray(v[measure], dtype=np.float64) for v in results["per_frame"].values()]
    if normalized:
        x = np.linspace(0, 1, num_points)
        ys = [np.interp(x, np.linspace(0, 1, len(c)), c) for c in curves]
        return x, np.mean(ys, axis=0)
    length = int(np.median([len(c) for c in curves]))
    y = np.array([np.mean([c[t] for c in curves if len(c) > t]) for t in range(length)])
    return np.arange(1, length + 1), y  # frame 0 is the given mask: scored frames start at 1


def attribute_scores(results: dict, attributes: Attributes, measure: str = "J") -> dict[str, float]:
    """{attribute: mean over the scored sequences having it of the sequence's mean (over objects) measure};
    attributes: `vidcolor.io.davis.read_attributes` of a db_info_davis2016.yml."""
    names, seq_attrs = attributes
    per_seq: dict[str, list[float]] = {}
    for obj, scores in results["per_object"].items():
        per_seq.setdefault(obj.rsplit("_", 1)[0], []).append(scores[measure])
    out = {}
    for attr in names:
        vals = [np.mean(v) for seq, v in per_seq.items() if attr in seq_attrs.get(seq, [])]
        if vals:
            out[attr] = float(np.mean(vals))
    return out


def _save(fig, path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100, bbox_inches="tight")
    pyplot().close(fig)


def plot_over_time(methods: dict[str, dict], path, measure: str = "J", normalized: bool = False) -> None:
    """Fig. 5: the measure (averaged over objects) versus time in the video, one line per method."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, results in methods.items():
        x, y = curve_over_time(results, measure, normalized)
        ax.plot(x, y, label=name)
    ax.set_xlabel("normalized time in video" if normalized else "frame")
    ax.set_ylabel(f"{measure} (mean over objects)")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend()
    _save(fig, path)


def plot_per_attribute(
    methods: dict[str, dict], attributes: Attributes, path, measure: str = "J", baseline: str | None = None
) -> None:
    """Fig. 6: mean measure per DAVIS attribute, grouped bars per method. With `baseline` (a method name, e.g. the
    flow tracker) attributes are sorted by the first other method's relative gain over it, as in the paper."""
    plt = pyplot()
    scores = {name: attribute_scores(r, attributes, measure) for name, r in methods.items()}
    attrs = sorted(set().union(*[s.keys() for s in scores.values()]))
    if baseline is not None and baseline in scores:
        others = [n for n in scores if n != baseline]
        if others:
            lead, base = scores[others[0]], scores[baseline]
            attrs.sort(key=lambda a: -(lead.get(a, 0) - base.get(a, 0)) / max(base.get(a, 0), 1e-6))
    fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(attrs) * max(1, len(scores)) / 2), 4))
    width = 0.8 / max(1, len(scores))
    for i, (name, s) in enumerate(scores.items()):
        ax.bar(np.arange(len(attrs)) + i * width, [s.get(a, np.nan) for a in attrs], width, label=name)
    ax.set_xticks(np.arange(len(attrs)) + 0.4 - width / 2)
    ax.set_xticklabels(attrs, rotation=45)
    ax.set_ylabel(f"{measure} (mean over sequences)")
    ax.set_ylim(0, 1)
    ax.legend()
    _save(fig, path)


def plot_failures(report: dict, path: str | os.PathLike) -> None:
    """Scatter of J (x) vs color error (y) per event, the two thresholds as lines, the table as the title."""
    plt = pyplot()
    j = np.array([e["J"] for e in report["events"]], np.float64)
    err = np.array([e["color_error"] for e in report["events"]], np.float64)
    fig, ax = plt.subplots(figsize=(5, 4), dpi=100)
    try:
        ax.scatter(j, err, s=8, alpha=0.5, color="tab:blue", edgecolors="none")
        ax.axvline(report["j_threshold"], color="tab:red", lw=1, label=f"J = {report['j_threshold']:g}")
        ax.axhline(
            report["color_threshold"],
            color="tab:orange",
            lw=1,
            label=f"color error = {report['color_threshold']:.2f} ({report['color_threshold_rule']})",
        )
        ax.set_xlim(-0.02, 1.02)
        ax.set_xlabel("J (tracking)")
        ax.set_ylabel("mean ab error in GT mask (colorization)")
        ax.set_title(
            f"odds ratio {report['odds_ratio']:.2f} [{report['ci_low']:.2f}, {report['ci_high']:.2f}]  "
            f"a={report['a']} b={report['b']} c={report['c']} d={report['d']}",
            fontsize=9,
        )
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        with atomic_path(path) as tmp:
            fig.savefig(tmp)
    finally:
        plt.close(fig)


def plot_confidence(confidence, path, annotated=(), suggested=()) -> None:
    """The tracker's confidence per frame (``float T``, NaN: none) with the annotated frames (green) and the
    suggested next ones (red) marked: `vidcolor track`'s confidence.png."""
    plt = pyplot()
    c = np.asarray(confidence, dtype=np.float64)
    fig, ax = plt.subplots(figsize=(6, 2.2))
    ax.plot(np.arange(len(c)), c, color="black", lw=1)
    for t in annotated:
        ax.axvline(t, color="tab:green", lw=1.5, alpha=0.8)
    for t in suggested:
        ax.axvline(t, color="tab:red", lw=1, ls="--")
    ax.set_ylim(0, 1.02)
    ax.set_xlim(0, max(1, len(c) - 1))
    ax.set_xlabel("frame (green: given masks, red dashed: suggested next)")
    ax.set_ylabel("confidence")
    fig.tight_layout()
    _save(fig, path)


def plot_rounds(methods: dict[str, list[dict]], path, measure: str = "J&F-Mean") -> None:
    """J&F against the number of annotated frames (XMem++'s figure): one line per method from its rounds
    (``[{"annotations": k, measure: value, measure + "-unannotated": value}, ...]``), solid with the annotated
    frames counted, dashed without them."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5 + (1.6 if len(methods) > 3 else 0), 3.5))
    for i, (name, rows) in enumerate(methods.items()):
        k = [r["annotations"] for r in rows]
        color = f"C{i}"
        ax.plot(k, [100 * r[measure] for r in rows], "o-", color=color, label=name)
        if all(f"{measure}-unannotated" in r for r in rows):
            ax.plot(k, [100 * r[f"{measure}-unannotated"] for r in rows], "o--", color=color, alpha=0.6)
    ax.set_xlabel("annotated frames per video (dashed: scored without them)")
    ax.set_ylabel(measure)
    ax.set_xticks(sorted({r["annotations"] for rows in methods.values() for r in rows}))
    ax.grid(alpha=0.3)
    if len(methods) > 3:  # beside the axes: many lines would hide under it
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    else:
        ax.legend()
    _save(fig, path)


def plot_table(
    rows: list[str], columns: list[str], values, path: str | os.PathLike, title: str = "", ylabel: str = "score (%)"
) -> None:
    """One panel per column (a figure such as DAVIS J&F or JHMDB PCK@0.1), one horizontal bar per row (a run, in
    the table's order, top to bottom, its value written at the bar's end; each row one colour in every panel);
    values ``rows x columns`` (NaN: not scored, no bar)."""
    plt = pyplot()
    values = np.asarray(values, dtype=np.float64).reshape(len(rows), len(columns))
    k = 20 if len(rows) > 10 else 10  # distinct colours
    colors = plt.get_cmap(f"tab{k}")(np.arange(len(rows)) % k)
    top = float(np.nanmax(values)) if np.isfinite(values).any() else 0.0
    fig, axes = plt.subplots(
        1, max(1, len(columns)), figsize=(2.3 * len(columns) + 2, 0.28 * len(rows) + 1.2), sharey=True, squeeze=False
    )
    y = np.arange(len(rows))
    for ax, column, col in zip(axes[0], columns, values.T):
        ax.barh(y, np.nan_to_num(col, nan=0.0), color=colors)
        for i in np.flatnonzero(np.isfinite(col)):
            ax.text(col[i] + 0.01 * top, i, f"{col[i]:.1f}", va="center", fontsize=7)
        ax.set_xlim(0, 1.18 * top or 1.0)
        ax.set_title(column, fontsize=9)
        ax.set_xlabel(ylabel, fontsize=8)
        ax.grid(axis="x", alpha=0.3)
    axes[0][0].set_yticks(y, rows, fontsize=8)
    axes[0][0].invert_yaxis()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path)
