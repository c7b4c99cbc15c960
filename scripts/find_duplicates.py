"""Code written twice: runs of N or more identical lines (stripped, comments and blank lines dropped) that occur in
more than one place under src/. A rough finder (no parsing), for the closing notes of clean-up work.

    python scripts/find_duplicates.py [--lines 6] [ROOT ...]
"""

from __future__ import annotations

import argparse
import hashlib
from collections import defaultdict
from pathlib import Path


def code_lines(path: Path) -> list[tuple[int, str]]:
    out = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        text = line.split("  #")[0].strip()
        if (
            text
            and not text.startswith(("#", '"""', "from ", "import "))
            and text not in {")", "]", "}", "else:", "try:", "return"}
        ):
            out.append((number, text))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("roots", nargs="*", default=["src"])
    parser.add_argument("--lines", type=int, default=6, help="the shortest run reported")
    args = parser.parse_args()
    windows: dict[str, list[tuple[Path, int]]] = defaultdict(list)
    for root in args.roots:
        for path in sorted(Path(root).rglob("*.py")):
            lines = code_lines(path)
            for i in range(len(lines) - args.lines + 1):
                key = hashlib.sha1("\n".join(t for _, t in lines[i : i + args.lines]).encode()).hexdigest()
                windows[key].append((path, lines[i][0]))
    seen: set[tuple[Path, int]] = set()
    groups = 0
    for places in windows.values():
        if len(places) < 2 or any(p in seen for p in places):
            continue
        seen.update((path, line + k) for path, line in places for k in range(args.lines * 2))
        groups += 1
        print(" = ".join(f"{path}:{line}" for path, line in places))
    print(f"{groups} runs of >= {args.lines} identical code lines in more than one place")


if __name__ == "__main__":
    main()
