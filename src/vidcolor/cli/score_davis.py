"""`vidcolor score-davis root=DAVIS results=FOLDER [sequences=a,b] [out=metrics.json]`: official J&F of a folder.

Plain key=value arguments (no Hydra needed for four options); prints the table, optionally writes JSON. The results
folder may be a DAVIS results folder (`<seq>/<frame>.png`, as `vidcolor eval` writes) or the `out=` of `vidcolor
track video=<DAVIS root>` (`<seq>/masks/<frame>.png`), told per sequence.
"""

# Function-local imports: the scorer and the JSON writer load only when it runs, so `--help` and a bad argument
# answer without them.

from __future__ import annotations

import sys

from vidcolor.cli import user_errors
from vidcolor.errors import InputError
from vidcolor.io.atomic import write_strict_json

USAGE = "usage: vidcolor score-davis root=DAVIS_ROOT results=RESULTS_DIR [sequences=a,b,...] [out=metrics.json]"
KEYS = {"root", "results", "sequences", "out"}


def parse(argv: list[str]) -> dict[str, str]:
    args = {}
    for token in argv:
        key, sep, value = token.lstrip("-").partition("=")
        if not sep or key not in KEYS:
            raise InputError(f"unexpected argument {token!r}; {USAGE}")
        args[key] = value
    for key in ("root", "results"):
        if not args.get(key):
            raise InputError(f"missing {key}=...; {USAGE}")
    return args


def format_table(scores: dict) -> str:
    keys = ["J&F-Mean", "J-Mean", "J-Recall", "J-Decay", "F-Mean", "F-Recall", "F-Decay"]
    lines = ["  ".join(f"{k:>9}" for k in keys), "  ".join(f"{scores[k]:9.4f}" for k in keys), ""]
    lines.append(f"{'object':<24} {'J':>7} {'F':>7}")
    lines += [f"{name:<24} {v['J']:7.4f} {v['F']:7.4f}" for name, v in scores["per_object"].items()]
    return "\n".join(lines)


@user_errors
def main(argv: list[str] | None = None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    if any(a in ("-h", "--help", "help") for a in argv):
        print(USAGE)
        return {}
    args = parse(argv)
    from vidcolor.evaluation.davis import score_results

    sequences = [s for s in args.get("sequences", "").split(",") if s] or None
    scores = score_results(args["root"], args["results"], sequences)
    print(format_table(scores))
    print(f"\n{len(scores['per_object'])} objects, {scores['seconds']:.1f} s")
    if args.get("out"):
        write_strict_json(args["out"], scores)
    return scores


if __name__ == "__main__":
    main()
