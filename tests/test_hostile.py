"""What a hostile user still broke (issue 33): outputs over inputs, prepare-videos under faults, option values, the
API's edges. One test per item of the issue, each failing before its fix: one line (exit 2; in the API one
InputError), nothing lost, nothing half-written under a final name."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from test_cli import compose_track, patch_mask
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


# ---- 2. out/masks/ holding files the project did not write --------------------------------------------------------

def test_item2_masks_folder_of_other_files_is_kept(tmp_path, clip, monkeypatch, capsys):
    video, mask = clip
    out = tmp_path / "out"
    (out / "masks").mkdir(parents=True)
    (out / "masks" / "my_notes.txt").write_text("mine")
    write_label_png(out / "masks" / "annotation.png", patch_mask(0))
    args = ["track", f"video={video}", f"mask={mask}", "method=identity", f"out={out}"]
    line = error_line(cli(monkeypatch, capsys, *args), "track")
    assert f"{out / 'masks'}: holds 2 file(s) this command did not write" in line and "overwrite=true" in line
    assert (out / "masks" / "my_notes.txt").read_text() == "mine"
    status, _ = cli(monkeypatch, capsys, *args, "overwrite=true")           # asked for: replaced
    assert status == 0 and len(list((out / "masks").glob("*.png"))) == 6
    status, _ = cli(monkeypatch, capsys, *args)                             # its own outputs: a rerun replaces them
    assert status == 0 and not (out / "masks" / "my_notes.txt").exists()


# ---- 3. a folder rerun after another checkpoint was copied onto the same path ------------------------------------

def test_item3_folder_rerun_knows_the_checkpoint_by_content(tmp_path):
    import shutil

    import torch

    from test_preset import tiny_checkpoint
    from test_rough_edges import davis_like
    from vidcolor.cli.track import run

    root, out, ckpt = davis_like(tmp_path / "davis", num_frames=3), tmp_path / "out", tmp_path / "model.ckpt"
    tiny_checkpoint(tmp_path / "a.ckpt")
    other = torch.load(tiny_checkpoint(tmp_path / "b.ckpt"), weights_only=True)
    key = next(k for k in other["state_dict"] if k.endswith("weight"))
    other["state_dict"][key] = -other["state_dict"][key]                    # another model, the same size
    torch.save(other, tmp_path / "b.ckpt")
    shutil.copy(tmp_path / "a.ckpt", ckpt)
    args = [f"video={root}", f"ckpt={ckpt}", "device=cpu", f"out={out}"]
    assert run(compose_track(args)).done == ["alpha", "beta"]
    assert run(compose_track(args)).skipped == ["alpha", "beta"]            # the same model: skipped
    stat = ckpt.stat()
    shutil.copy(tmp_path / "b.ckpt", ckpt)
    os.utime(ckpt, ns=(stat.st_atime_ns, stat.st_mtime_ns))                 # even the same time stamp
    with pytest.raises(InputError, match=r"alpha/done.json: finished with model_sha256=[0-9a-f]{16}, this run asks "
                                         r"model_sha256=[0-9a-f]{16}"):
        run(compose_track(args))
    assert run(compose_track([*args, "overwrite=true"])).redone == ["alpha", "beta"]


# ---- 4. VIDCOLOR_MODEL set but naming nothing ---------------------------------------------------------------------

def test_item4_vidcolor_model_naming_nothing_is_an_error(tmp_path, clip, monkeypatch, capsys):
    import vidcolor
    from vidcolor.errors import CheckpointError

    video, mask = clip
    for given, what in ((tmp_path / "nowhere", "no such file"), (tmp_path, "a folder that is not an export (no embedder.json)")):
        monkeypatch.setenv("VIDCOLOR_MODEL", str(given))
        line = error_line(cli(monkeypatch, capsys, "track", f"video={video}", f"mask={mask}", "device=cpu",
                              f"out={tmp_path / 'out'}"), "track")
        assert line == (f"vidcolor track: error: VIDCOLOR_MODEL={given}: {what}; point it at a .ckpt (or a "
                        "`vidcolor export` folder), or unset it to use the shipped model"), line
        with pytest.raises(CheckpointError, match=r"^VIDCOLOR_MODEL="):
            vidcolor.load()
    assert not (tmp_path / "out" / "masks").exists()
