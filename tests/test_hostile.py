"""What a hostile user still broke (issue 33): outputs over inputs, prepare-videos under faults, option values, the
API's edges. One test per item of the issue, each failing before its fix: one line (exit 2; in the API one
InputError), nothing lost, nothing half-written under a final name."""

from __future__ import annotations

from pathlib import Path

import pytest

from test_cli import patch_mask
from test_rough_edges import clip, cli, error_line, frame_folder  # noqa: F401 (fixture)
from vidcolor.errors import InputError
from vidcolor.io.images import write_label_png


def listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


# ---- 1. out= is, lies inside or holds the input -----------------------------------------------------------------

def test_item1_out_over_the_input_is_refused(tmp_path, clip, monkeypatch, capsys):
    frames = frame_folder(tmp_path / "frames", 4)
    write_label_png(tmp_path / "first.png", patch_mask(0))
    before = listing(frames)
    for out in (frames, frames / "results"):
        line = error_line(cli(monkeypatch, capsys, "track", f"video={frames}", f"mask={tmp_path / 'first.png'}",
                              "method=identity", f"out={out}"), "track")
        assert f"out={out}: the output folder " in line and f"the input video={frames}" in line, line
        assert listing(frames) == before                                 # not a file added (.hydra/ neither)
    video, mask = clip
    line = error_line(cli(monkeypatch, capsys, "track", f"video={video}", f"mask={mask}", "method=identity",
                          f"out={tmp_path}"), "track")
    assert "the output folder holds the input video=" in line
    line = error_line(cli(monkeypatch, capsys, "track-points", f"video={frames}", f"points={tmp_path / 'p.csv'}",
                          f"out={frames}"), "track-points")
    assert "the output folder is the input video=" in line
    for command in ("colorize", "embed-pca"):
        line = error_line(cli(monkeypatch, capsys, command, f"video={frames}", "ckpt=random", f"out={frames / 'x'}"),
                          command)
        assert "the output folder lies inside the input video=" in line
    from vidcolor.data.prepare import prepare_tree

    with pytest.raises(InputError, match=r"out=.*: the output folder holds the input src="):
        prepare_tree(tmp_path / "frames", tmp_path)
    import vidcolor

    with pytest.raises(InputError, match=r"the output folder is the input video="):
        vidcolor.load("random").track_to(frames, patch_mask(0), frames)
    assert listing(frames) == before
