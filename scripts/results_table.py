"""Print one Markdown table from the summary.json of several `vidcolor eval` run dirs.

    python scripts/results_table.py outputs/demo/eval_*        (also writes nothing: redirect or tee it)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

COLUMNS = [("davis", "J&F-Mean"), ("davis", "J-Mean"), ("davis", "F-Mean"),
           ("jhmdb", "pck@0.1"), ("jhmdb", "pck@0.2"), ("badja", "pck@0.1"), ("badja", "pck@0.2")]


def main(run_dirs: list[str]) -> None:
    rows = []
    for run in run_dirs:
        path = Path(run) / "summary.json"
        if path.is_file():
            rows.append(json.loads(path.read_text()))
    used = [(t, k) for t, k in COLUMNS if any(k in r["tasks"].get(t, {}) for r in rows)]
    print("| method | " + " | ".join(f"{t} {k}" for t, k in used) + " |")
    print("|---|" + "---|" * len(used))
    for r in rows:
        cells = [r["tasks"].get(t, {}).get(k) for t, k in used]
        print(f"| {r['name']} | " + " | ".join("" if c is None else f"{100 * c:.1f}" for c in cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
