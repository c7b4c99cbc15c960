"""Plots of DAVIS scores (matplotlib, Agg): J over time in the video (paper Fig. 5) and per attribute (Fig. 6).

`results` is what evaluation.davis.score_results returns (needs "per_frame"); several methods go on one figure
as {method_name: results}. Figures are written atomically as PNG.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import yaml

from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path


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


def sequence_attributes(db_info: str | os.PathLike) -> tuple[list[str], dict[str, list[str]]]:
    """Read db_info_davis2016.yml -> (attribute names in file order, {sequence: [attributes]})."""
    path = Path(db_info)
    if not path.is_file():
        raise InputError(f"{path}: DAVIS attribute file not found (db_info_davis2016.yml)")
    info = yaml.safe_load(path.read_text())
    try:
        return list(info["attributes"]), {s["name"]: list(s["attributes"]) for s in info["sequences"]}
    except (KeyError, TypeError) as err:
        raise InputError(f"{path}: expected keys 'attributes' and 'sequences' [{{name, attributes}}]") from err


def attribute_scores(results: dict, db_info, measure: str = "J") -> dict[str, float]:
    """{attribute: mean over the scored sequences having it of the sequence's mean (over objects) measure}."""
    names, seq_attrs = sequence_attributes(db_info)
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


def plot_per_attribute(methods: dict[str, dict], db_info, path, measure: str = "J", baseline: str | None = None) -> None:
    """Fig. 6: mean measure per DAVIS attribute, grouped bars per method. With `baseline` (a method name, e.g. the
    flow tracker) attributes are sorted by the first other method's relative gain over it, as in the paper."""
    plt = pyplot()
    scores = {name: attribute_scores(r, db_info, measure) for name, r in methods.items()}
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
