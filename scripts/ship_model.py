"""Write the inference part of a training checkpoint (net weights, color centroids, model config, metadata and a
model card) as the shipped model, atomically:

    python scripts/ship_model.py outputs/study/match/checkpoints/last.ckpt assets/models/cpu_track/model.ckpt \
        --card assets/models/cpu_track/card.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from vidcolor.checkpoint import load_checkpoint, slim_checkpoint
from vidcolor.errors import VidcolorError


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ckpt", help="a .ckpt written by `vidcolor train`")
    ap.add_argument("out", help="where the slim checkpoint goes")
    ap.add_argument("--card", help="a JSON file (how it was trained, its scores) stored in the checkpoint")
    args = ap.parse_args()
    try:
        card = json.loads(Path(args.card).read_text()) if args.card else None
        out = slim_checkpoint(args.ckpt, args.out, card)
        loaded = load_checkpoint(out)
    except (VidcolorError, OSError, json.JSONDecodeError) as err:
        print(f"ship_model: error: {err}", file=sys.stderr)
        return 2
    print(f"{out}: {out.stat().st_size / 1e6:.2f} MB, net {loaded.net.config}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
