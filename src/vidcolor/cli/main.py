"""`vidcolor <command> [hydra overrides...]`: dispatch to one Hydra entry point per command."""

# Function-local imports: each command's module only when it is the one asked for.

from __future__ import annotations

import importlib
import os
import sys

COMMANDS = {
    "train": ("vidcolor.cli.train", "train the embedding net by colorization (Hydra: conf/train.yaml)"),
    "prepare-videos": (
        "vidcolor.cli.prepare_videos",
        "re-encode a Kinetics-style tree for training (256 px, short GOP)",
    ),
    "fit-colors": ("vidcolor.cli.fit_colors", "fit the k-means color bins on training videos"),
    "eval": ("vidcolor.cli.evaluate", "track DAVIS / JHMDB / BADJA with a checkpoint or baseline and score"),
    "score-davis": ("vidcolor.cli.score_davis", "score a DAVIS results folder (official J&F protocol)"),
    "track": ("vidcolor.cli.track", "propagate a first-frame mask through a video"),
    "track-points": ("vidcolor.cli.track_points", "propagate first-frame (x, y) points through a video"),
    "colorize": ("vidcolor.cli.colorize", "colorize a gray video from color reference frames"),
    "export": ("vidcolor.cli.export", "export the embedding net (torch.export) with a parity check"),
    "embed-pca": ("vidcolor.cli.embed_pca", "PCA of embeddings to RGB for a video"),
    "app": ("vidcolor.cli.app", "a local web page: mark a first frame, track it, browse eval runs"),
}


def usage() -> str:
    lines = ["usage: vidcolor <command> [key=value ...]", "", "commands:"]
    lines += [f"  {name:<14} {help_}" for name, (_, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main() -> None:
    if len(sys.argv) >= 2 and sys.argv[1] in {"-h", "--help", "help"}:
        try:
            print(usage(), flush=True)
        except BrokenPipeError:  # `vidcolor --help | head -3`: the reader left early; nothing more to say
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(0)
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        # a usage error: to stderr (stdout may be piped somewhere), naming the unknown command
        if len(sys.argv) >= 2:
            print(
                f"vidcolor: error: unknown command {sys.argv[1]!r}; choose one of {', '.join(COMMANDS)}",
                file=sys.stderr,
            )
        print(usage(), file=sys.stderr)
        sys.exit(2)
    command = sys.argv.pop(1)
    module = importlib.import_module(COMMANDS[command][0])
    # Hydra reads the overrides from sys.argv[1:]; Lightning's DDP launcher re-runs `python sys.argv[0]
    # sys.argv[1:]` for the other ranks: argv[0] must be a script that runs this command (each cli module does)
    sys.argv[0] = module.__file__
    import vidcolor.cli

    vidcolor.cli.PROG = f"vidcolor {command}"
    with vidcolor.cli.one_line_errors():  # input problems and Ctrl-C outside the task function: one line too
        if command != "score-davis":  # plain key=value arguments there, no Hydra grammar
            from vidcolor.cli.guards import check_overrides

            check_overrides(sys.argv[1:])
        module.main()


if __name__ == "__main__":
    main()
