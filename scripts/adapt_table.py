"""The adaptation study's table and plot from its runs (scripts/adapt_study.sh): one row per run folder with a
summary.json (`vidcolor eval`), its adaptation, J&F / J / F and seconds per video.

    python scripts/adapt_table.py outputs/study6 --prefix u_ --plot docs/img/adapt_study.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def rows(folder: Path, prefix: str = "") -> list[dict]:
    out = []
    for summary in sorted(folder.glob(f"{prefix}*/summary.json")):
        data = json.loads(summary.read_text())
        davis = data["tasks"].get("davis", {})
        adapt = data.get("adapt") or {"kind": "none"}
        active = adapt.get("kind", "none") != "none" and adapt.get("steps", 0) > 0
        out.append(
            {
                "name": summary.parent.name,
                "kind": adapt["kind"] if active else "none",
                "steps": adapt.get("steps", 0) if active else 0,
                "lr": adapt.get("lr"),
                "params": adapt.get("params"),
                "seed": adapt.get("seed"),
                "jf": 100 * davis.get("J&F-Mean", float("nan")),
                "j": 100 * davis.get("J-Mean", float("nan")),
                "f": 100 * davis.get("F-Mean", float("nan")),
                "adapt_sec": davis.get("adapt_seconds_per_video", 0.0),
                "sec": davis.get("seconds_per_video", float("nan")),
            }
        )
    return out


def table(found: list[dict]) -> str:
    lines = [
        "| run | adaptation | J&F | J | F | adapt s / video | adapt + track s / video |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in found:
        what = (
            "none"
            if r["kind"] == "none"
            else f"{r['kind']}, {r['steps']} steps, lr {r['lr']:g}, {r['params']}, seed {r['seed']}"
        )
        lines.append(
            f"| {r['name']} | {what} | {r['jf']:.1f} | {r['j']:.1f} | {r['f']:.1f} | {r['adapt_sec']:.1f} "
            f"| {r['sec']:.1f} |"
        )
    return "\n".join(lines)


def plot(found: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    base = [r for r in found if r["kind"] == "none"]
    for kind, style in (("first_mask", "o-"), ("colorize", "s-"), ("both", "^-")):
        pts = sorted(
            (r["steps"], r["jf"])
            for r in found
            if r["kind"] == kind and r["lr"] == 1e-4 and r["params"] == "all" and r["seed"] == 0
        )
        if pts:
            ax.plot(
                [0] + [p[0] for p in pts],
                [base[0]["jf"] if base else float("nan")] + [p[1] for p in pts],
                style,
                label=kind,
            )
    if base:
        ax.axhline(base[0]["jf"], color="gray", lw=0.8, ls="--", label="no adaptation")
    ax.set_xlabel("adaptation steps per video (lr 1e-4, all layers)")
    ax.set_ylabel("davis-tune J&F")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--prefix", default="")
    ap.add_argument("--plot", type=Path)
    ap.add_argument("--title", default="test-time adaptation, davis-tune (choosing set)")
    args = ap.parse_args(argv)
    found = rows(args.folder, args.prefix)
    print(table(found))
    if args.plot:
        plot(found, args.plot, args.title)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
