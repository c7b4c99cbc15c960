"""Write the inference part of a training checkpoint (net weights, color centroids, model config, metadata, a
model card and its inference preset) as the shipped model, atomically:

    python scripts/ship_model.py outputs/study/match/checkpoints/last.ckpt assets/models/cpu_track/model.ckpt \
        --card assets/models/cpu_track/card.json --preset cpu_track

--preset NAME stores conf/propagator/NAME.yaml as composed by Hydra (its defaults chain), with --preset-overrides
KEY=VALUE ... on it: `vidcolor eval` / `track` / `track-points` / `colorize` run the model with it unless the
command line gives propagator= or propagator.KEY= (vidcolor.presets). --adapt KIND [--adapt-overrides KEY=VALUE ...]
stores conf/adapt/KIND.yaml with it: the model then adapts to each video by default (adapt=none turns it off).
Without --preset the source's stored preset,
if any, is kept. --metadata-only re-tags a checkpoint as it is (every key and the state dict untouched), e.g. the
shipped model in place:

    python scripts/ship_model.py assets/models/cpu_track/model.ckpt assets/models/cpu_track/model.ckpt \
        --preset cpu_track --metadata-only
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from vidcolor.checkpoint import load_checkpoint, read_checkpoint, rewrite_metadata, slim_checkpoint
from vidcolor.errors import InputError, VidcolorError
from vidcolor.presets import compose_adaptation, compose_preset, stored_preset


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ckpt", help="a .ckpt written by `vidcolor train`")
    ap.add_argument("out", help="where the slim checkpoint goes")
    ap.add_argument("--card", help="a JSON file (how it was trained, its scores) stored in the checkpoint")
    ap.add_argument("--preset", help="a conf/propagator preset name stored as the model's inference setting")
    ap.add_argument(
        "--preset-overrides",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="propagator overrides on --preset (e.g. temperature=0.1)",
    )
    ap.add_argument(
        "--adapt", help="a conf/adapt option stored with --preset: the model's default test-time adaptation"
    )
    ap.add_argument(
        "--adapt-overrides",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="adaptation fields changed on --adapt (e.g. steps=50)",
    )
    ap.add_argument(
        "--metadata-only",
        action="store_true",
        help="keep the checkpoint as it is and set only its card / preset (no re-slimming)",
    )
    return ap.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        if args.preset_overrides and not args.preset:
            raise InputError("--preset-overrides needs --preset NAME (the conf/propagator preset they change)")
        if (args.adapt or args.adapt_overrides) and not args.preset:
            raise InputError("--adapt needs --preset NAME (the adaptation is stored in the inference preset)")
        card = json.loads(Path(args.card).read_text()) if args.card else None
        adapt = compose_adaptation(args.adapt, args.adapt_overrides) if args.adapt else None
        preset = compose_preset(args.preset, args.preset_overrides, adapt) if args.preset else None
        write = rewrite_metadata if args.metadata_only else slim_checkpoint
        out = write(args.ckpt, args.out, card=card, preset=preset)
        loaded = load_checkpoint(out)
        stored = stored_preset(read_checkpoint(out), out)
    except (VidcolorError, OSError, json.JSONDecodeError) as err:
        print(f"ship_model: error: {err}", file=sys.stderr)
        return 2
    print(f"{out}: {out.stat().st_size / 1e6:.2f} MB, net {loaded.net.config}, preset {stored}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
