"""The motion study's promoted run as a curve (docs/motion_study.md, item 5): davis-tune J&F and the validation
pointer diagnostics against training iterations, for the layered run and the reference recipe, with identity and
the shipped v2 for scale.

    python scripts/motion_curve.py [--out docs/img/motion_curve.png]     (from the repository root)

Reads what the study's commands wrote (nothing is recomputed): the sweep tables of `bash scripts/tune_eval.sh
<snapshot> s5_<run>_<N>_T cpu_track 'propagator.temperature=...'` (outputs/study/tune_*/sweep_table.csv) and the
runs' CSV logs (outputs/study5/<run>/csv/metrics.csv: val/perplexity and val/shift_acc every 300 iterations).
Prints the table it plots. The scores are davis-tune's: sequences for choosing, never a reported result.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

STUDY = Path("outputs") / "study"  # from the repository root, where the study's commands ran
RUNS = Path("outputs") / "study5"
# iterations -> the sweep folder of that snapshot (tune_eval.sh names)
LAYERED = {
    300: "tune_s5_layered",
    600: "tune_s5_layered_600_T",
    900: "tune_s5_layered_900_T",
    1200: "tune_s5_layered_1200_T",
    1500: "tune_s5_layered_1500_T",
    1800: "tune_s5_layered_1800_T",
    2100: "tune_s5_layered_2100_T",
    2400: "tune_s5_layered_2400_T",
    2700: "tune_s5_layered_2700_T",
}
REFERENCE = {300: "tune_s5_ref", 600: "tune_s5_ref_600"}
REFERENCE_SEED1 = {300: "tune_s5_ref_seed1"}
V2 = {900: ("tune_v2_tune10", "tune_v2_tune10_T")}  # the shipped model (the reference recipe at 900): T 0.05; 0.03, 0.1
IDENTITY = RUNS / "identity_tune" / "summary.json"
T_MAIN = "0.05"  # the shipped preset's temperature


def scores(folders: str | tuple[str, ...]) -> dict[str, float]:
    """temperature -> davis-tune J&F in percent, over the sweep folder(s) (a one-job sweep: the preset's T 0.05)."""
    out = {}
    for folder in (folders,) if isinstance(folders, str) else folders:
        path = STUDY / folder / "sweep_table.csv"
        out.update(_scores(path) if path.is_file() else {})
    return out


def _scores(path: Path) -> dict[str, float]:
    out = {}
    for row in csv.DictReader(path.open()):
        setting = row["setting"]
        t = setting.split("=")[1] if "temperature=" in setting else T_MAIN
        out[t] = 100 * float(row["davis/J&F-Mean"])
    return out


def curve(runs: dict) -> list[tuple[int, float, float]]:
    """(iterations, J&F at T 0.05, best J&F over the temperatures scored) for the snapshots scored so far."""
    points = []
    for step, folder in sorted(runs.items()):
        s = scores(folder)
        if s:
            points.append((step, s.get(T_MAIN, max(s.values())), max(s.values())))
    return points


def diagnostics(run: str) -> list[tuple[int, float, float]]:
    """(iterations, val/perplexity, val/shift_acc in percent) from a run's CSV log (appended across resumes)."""
    path = RUNS / run / "csv" / "metrics.csv"
    if not path.is_file():
        return []
    rows = [r for r in csv.DictReader(path.open()) if r.get("val/perplexity")]
    return [(int(r["step"]) + 1, float(r["val/perplexity"]), 100 * float(r["val/shift_acc"])) for r in rows]


def main() -> None:
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs") / "img" / "motion_curve.png")
    args = ap.parse_args()

    layered, ref, ref1, v2 = curve(LAYERED), curve(REFERENCE), curve(REFERENCE_SEED1), curve(V2)
    identity = 100 * json.loads(IDENTITY.read_text())["tasks"]["davis"]["J&F-Mean"] if IDENTITY.is_file() else None
    print("| iterations | layered J&F (T 0.05) | layered best T | reference (T 0.05) |")
    print("|---|---|---|---|")
    ref_at = {s: j for s, j, _ in ref}
    for step, j, best in layered:
        print(f"| {step} | {j:.1f} | {best:.1f} | {ref_at.get(step, float('nan')):.1f} |")

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4))
    ax.plot([p[0] for p in layered], [p[1] for p in layered], "o-", label="layered (T 0.05)")
    ax.plot([p[0] for p in layered], [p[2] for p in layered], ".--", alpha=0.6, label="layered (best T)")
    ax.plot([p[0] for p in ref], [p[1] for p in ref], "s-", label="reference recipe, seed 0")
    ax.plot([p[0] for p in ref1], [p[1] for p in ref1], "s", label="reference recipe, seed 1")
    ax.plot([p[0] for p in v2], [p[1] for p in v2], "*", markersize=14, label="v2, shipped (reference at 900)")
    if identity is not None:
        ax.axhline(identity, color="gray", linestyle=":", label=f"identity ({identity:.1f})")
    ax.set(xlabel="training iterations", ylabel="davis-tune J&F (%)", title="davis-tune (10 sequences, choosing)")
    ax.legend(fontsize=8)
    for run, marker in (("layered", "o-"), ("ref", "s-")):
        d = diagnostics(run)
        if d:
            bx.plot([p[0] for p in d], [p[1] for p in d], marker, label=f"{run}: val pointer perplexity")
            bx.plot(
                [p[0] for p in d],
                [p[2] for p in d],
                marker.replace("-", "--"),
                alpha=0.6,
                label=f"{run}: val shift acc (%)",
            )
    bx.set(xlabel="training iterations", title="validation pointer diagnostics (4 held-out videos)")
    bx.set_yscale("log")
    bx.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(f".{args.out.name}.tmp.png")
    fig.savefig(tmp, dpi=100)
    tmp.replace(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
