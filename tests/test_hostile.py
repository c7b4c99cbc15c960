"""What a hostile user still broke (issue 33): outputs over inputs, prepare-videos under faults, option values, the
API's edges. One test per item of the issue, each failing before its fix: one line (exit 2; in the API one
InputError), nothing lost, nothing half-written under a final name."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from test_cli import compose_track, patch_mask
from test_rough_edges import cli, clip, error_line, frame_folder  # noqa: F401 (fixture)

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
        line = error_line(
            cli(
                monkeypatch,
                capsys,
                "track",
                f"video={frames}",
                f"mask={tmp_path / 'first.png'}",
                "method=identity",
                f"out={out}",
            ),
            "track",
        )
        assert f"out={out}: the output folder " in line and f"the input video={frames}" in line, line
        assert listing(frames) == before  # not a file added (.hydra/ neither)
    video, mask = clip
    line = error_line(
        cli(monkeypatch, capsys, "track", f"video={video}", f"mask={mask}", "method=identity", f"out={tmp_path}"),
        "track",
    )
    assert "the output folder holds the input video=" in line
    line = error_line(
        cli(monkeypatch, capsys, "track-points", f"video={frames}", f"points={tmp_path / 'p.csv'}", f"out={frames}"),
        "track-points",
    )
    assert "the output folder is the input video=" in line
    for command in ("colorize", "embed-pca"):
        line = error_line(
            cli(monkeypatch, capsys, command, f"video={frames}", "ckpt=random", f"out={frames / 'x'}"), command
        )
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
    status, _ = cli(monkeypatch, capsys, *args, "overwrite=true")  # asked for: replaced
    assert status == 0 and len(list((out / "masks").glob("*.png"))) == 6
    status, _ = cli(monkeypatch, capsys, *args)  # its own outputs: a rerun replaces them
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
    other["state_dict"][key] = -other["state_dict"][key]  # another model, the same size
    torch.save(other, tmp_path / "b.ckpt")
    shutil.copy(tmp_path / "a.ckpt", ckpt)
    args = [f"video={root}", f"ckpt={ckpt}", "device=cpu", f"out={out}"]
    assert run(compose_track(args)).done == ["alpha", "beta"]
    assert run(compose_track(args)).skipped == ["alpha", "beta"]  # the same model: skipped
    stat = ckpt.stat()
    shutil.copy(tmp_path / "b.ckpt", ckpt)
    os.utime(ckpt, ns=(stat.st_atime_ns, stat.st_mtime_ns))  # even the same time stamp
    with pytest.raises(
        InputError,
        match=r"alpha/done.json: finished with model_sha256=[0-9a-f]{16}, this run asks "
        r"model_sha256=[0-9a-f]{16}",
    ):
        run(compose_track(args))
    assert run(compose_track([*args, "overwrite=true"])).redone == ["alpha", "beta"]


# ---- 4. VIDCOLOR_MODEL set but naming nothing ---------------------------------------------------------------------


def test_item4_vidcolor_model_naming_nothing_is_an_error(tmp_path, clip, monkeypatch, capsys):
    import vidcolor
    from vidcolor.errors import CheckpointError

    video, mask = clip
    for given, what in (
        (tmp_path / "nowhere", "no such file"),
        (tmp_path, "a folder that is not an export (no embedder.json)"),
    ):
        monkeypatch.setenv("VIDCOLOR_MODEL", str(given))
        line = error_line(
            cli(
                monkeypatch, capsys, "track", f"video={video}", f"mask={mask}", "device=cpu", f"out={tmp_path / 'out'}"
            ),
            "track",
        )
        assert line == (
            f"vidcolor track: error: VIDCOLOR_MODEL={given}: {what}; point it at a .ckpt (or a "
            "`vidcolor export` folder), or unset it to use the shipped model"
        ), line
        with pytest.raises(CheckpointError, match=r"^VIDCOLOR_MODEL="):
            vidcolor.load()
    assert not (tmp_path / "out" / "masks").exists()


# ---- 5-8. prepare-videos under faults --------------------------------------------------------------------------


def noise_tree(root: Path, count: int = 2) -> Path:
    """<root>/train/a/vNN.mp4: noise videos (they do not compress: each file is large)."""
    from vidcolor.io.video import write_video

    rng = np.random.default_rng(0)
    for i in range(count):
        write_video(root / "train" / "a" / f"v{i:02d}.mp4", rng.integers(0, 255, (6, 96, 96, 3), np.uint8), 30.0)
    return root


def test_item5_prepare_on_a_full_disk_fails_in_one_line(tmp_path, monkeypatch, capsys):
    import resource
    import signal

    src, out = noise_tree(tmp_path / "src"), tmp_path / "out"
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit: EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (16384, hard))  # a disk that takes 16 KB a file
    try:
        result = cli(
            monkeypatch,
            capsys,
            "prepare-videos",
            f"src={src}",
            f"out={out}",
            "workers=1",
            "progress=false",
            f"hydra.run.dir={tmp_path / 'run'}",
        )
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, handler)
    line = error_line(result, "prepare-videos")
    assert "error: prepared nothing: 2 of 2 videos could not be written: " in line and "cannot write" in line, line
    assert not list(out.glob("train/a/*.mp4")) and not list(out.glob("train/a/.*"))


def test_item6_prepare_workers_die_with_their_parent(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    import vidcolor.data.prepare as prepare

    script = (
        "import os, sys, time, multiprocessing\n"
        "from concurrent.futures import ProcessPoolExecutor\n"
        "from vidcolor.data.prepare import die_with_parent\n"
        "pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context('spawn'),"
        " initializer=die_with_parent, initargs=(os.getpid(),))\n"
        "print(pool.submit(os.getpid).result(), flush=True)\n"
        "pool.submit(time.sleep, 60)\n"  # a worker busy encoding a video
        "time.sleep(60)\n"
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env)
    worker = int(parent.stdout.readline())
    time.sleep(0.3)
    parent.send_signal(signal.SIGKILL)  # kill -9 of prepare-videos
    parent.wait()

    def alive(pid: int) -> bool:
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False

    deadline = time.monotonic() + 10
    while alive(worker) and time.monotonic() < deadline:
        time.sleep(0.05)
    still = alive(worker)
    if still:
        os.kill(worker, signal.SIGKILL)
    assert not still, "the worker outlived its parent"
    seen = {}

    class Pool:  # prepare_tree starts its workers so
        def __init__(self, *args, **kwargs):
            seen.update(kwargs)
            raise KeyboardInterrupt

    noise_tree(tmp_path / "src")
    prepare.ProcessPoolExecutor, real = Pool, prepare.ProcessPoolExecutor
    try:
        with pytest.raises(KeyboardInterrupt):
            prepare.prepare_tree(tmp_path / "src", tmp_path / "out", workers=2, progress=False)
    finally:
        prepare.ProcessPoolExecutor = real
    assert seen["initializer"] is prepare.die_with_parent and seen["initargs"] == (os.getpid(),)


def test_item7_prepare_bad_settings_are_one_line_before_any_work(tmp_path, monkeypatch, capsys):
    src, out = noise_tree(tmp_path / "src", 1), tmp_path / "out"
    run = [f"src={src}", f"out={out}", "workers=1", "progress=false", f"hydra.run.dir={tmp_path / 'run'}"]
    for bad, says in (
        ("preset=nosuch", "preset='nosuch': not known; choose one of ultrafast"),
        ("tune=nosuch", "tune='nosuch': not known; choose one of film"),
        ("crf=99", "crf=99: must be an integer >= 0 and <= 51"),
        ("workers=0", "workers=0: must be an integer >= 1 (or null)"),
    ):
        line = error_line(cli(monkeypatch, capsys, "prepare-videos", *run, bad), "prepare-videos")
        assert line == f"vidcolor prepare-videos: error: {says}" or says in line, line
        assert not (out / "prepare.json").exists()  # nothing recorded
    status, _ = cli(monkeypatch, capsys, "prepare-videos", *run, "preset=ultrafast")  # the corrected rerun
    assert status == 0 and json.loads((out / "prepare.json").read_text())["settings"]["preset"] == "ultrafast"


def test_item8_prepared_videos_without_a_readable_manifest_are_refused(tmp_path):
    from vidcolor.data.prepare import PrepareSettings, prepare_tree

    src, out = noise_tree(tmp_path / "src", 1), tmp_path / "out"
    prepare_tree(src, out, PrepareSettings(short_side=32), workers=1, progress=False)
    for damage in ("deleted", "unreadable"):
        (out / "prepare.json").unlink(missing_ok=True)
        if damage == "unreadable":
            (out / "prepare.json").write_text("{not json")
        with pytest.raises(
            InputError,
            match=rf"prepare.json: {'missing' if damage == 'deleted' else 'unreadable'},"
            r" but .* holds 1 prepared video\(s\) \(e.g. train/a/v00.mp4\)",
        ):
            prepare_tree(src, out, PrepareSettings(short_side=48), workers=1, progress=False)
    (out / "train" / "a" / "v00.mp4").unlink()  # no video left: a new start is fine
    assert prepare_tree(src, out, PrepareSettings(short_side=48), workers=1, progress=False).done


# ---- 9. the app restarted on the same out= ---------------------------------------------------------------------


def test_item9_app_restart_takes_new_job_folders_and_never_a_bare_error(tmp_path, davis_root, monkeypatch):
    gr = pytest.importorskip("gradio", reason="the app needs gradio: pip install -e '.[app]'")
    from types import SimpleNamespace

    from vidcolor.app import engine
    from vidcolor.app.page import AppConfig, Handlers

    upload = tmp_path / "uploads"
    upload.mkdir()

    def app():  # one start of `vidcolor app`
        return Handlers(AppConfig(work=tmp_path / "work", upload=upload, videos=davis_root, max_frames=60))

    first = app()
    video = first.open_listed("blackswan")[0]
    first.check(video, "annotation", None, None)
    again = app()  # restarted: jobs/0001 exists
    _, mask_path, _ = again.check(video, "annotation", None, None)
    assert Path(mask_path).parent.name == "0002"

    def broken(*args, **kwargs):
        raise RuntimeError("something deep broke")

    monkeypatch.setattr(engine, "track", broken)
    with pytest.raises(gr.Error) as err:
        again.run(
            video,
            "annotation",
            None,
            None,
            {},
            "identity baseline",
            None,
            None,
            engine.STORED_PRESET,
            3,
            engine.MODEL_ADAPT,
            SimpleNamespace(session_hash="s"),
            progress=lambda *a, **k: None,
        )
    assert err.value.message == "RuntimeError: something deep broke"


# ---- 10. a mask PNG claiming 20000x20000 pixels ---------------------------------------------------------------


def png_header_only(path: Path, width: int, height: int) -> Path:
    """A PNG that claims `width` x `height` palette pixels (its IHDR) and holds none: a few dozen bytes."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 3, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"PLTE", bytes(6))
        + chunk(b"IDAT", zlib.compress(b""))
        + chunk(b"IEND", b"")
    )
    return path


def test_item10_huge_mask_png_is_refused_before_decoding(tmp_path, clip, monkeypatch, capsys):
    video, _ = clip
    for side, says in (
        (20000, "mask of more than 89478485 pixels, refused before decoding"),
        (9000, "mask is 9000x9000 but the video is 64x64"),
    ):
        bomb = png_header_only(tmp_path / f"bomb{side}.png", side, side)
        line = error_line(
            cli(
                monkeypatch,
                capsys,
                "track",
                f"video={video}",
                f"mask={bomb}",
                "method=identity",
                f"out={tmp_path / 'out'}",
            ),
            "track",
        )
        assert line.startswith(f"vidcolor track: error: {bomb}: {says}"), line
    import vidcolor

    with pytest.raises(InputError, match=r"bomb20000.png: mask of more than \d+ pixels, refused before decoding"):
        vidcolor.load("random").track(video, tmp_path / "bomb20000.png")
    with pytest.raises(InputError, match=r"mask is 9000x9000 but the video is 64x64"):
        vidcolor.load("random").track(video, tmp_path / "bomb9000.png")


# ---- 11. frames that change size inside a video -----------------------------------------------------------------


def test_item11_frames_changing_size_are_one_line(tmp_path, monkeypatch, capsys):
    import av

    import vidcolor

    def part(path: Path, width: int) -> bytes:
        with av.open(str(path), "w", format="mpeg") as container:
            stream = container.add_stream("mpeg2video", rate=25)
            stream.width, stream.height, stream.pix_fmt = width, 64, "yuv420p"
            for i in range(3):
                frame = np.full((64, width, 3), 40 * i, np.uint8)
                container.mux(stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")))
            container.mux(stream.encode())
        return path.read_bytes()

    video = tmp_path / "resized.mpg"  # 64x64, then 96x64 (concatenated)
    video.write_bytes(part(tmp_path / "a.mpg", 64) + part(tmp_path / "b.mpg", 96))
    write_label_png(tmp_path / "first.png", patch_mask(0))
    line = error_line(
        cli(
            monkeypatch,
            capsys,
            "track",
            f"video={video}",
            f"mask={tmp_path / 'first.png'}",
            "method=identity",
            f"out={tmp_path / 'out'}",
        ),
        "track",
    )
    assert line == (
        f"vidcolor track: error: {video}: frame 2 is 96x64, the first is 64x64; re-encode the video at one size"
    ), line
    assert not (tmp_path / "out" / "masks").exists()
    model = vidcolor.load("random")
    frames = [np.zeros((64, 64, 3), np.uint8)] * 2 + [np.zeros((64, 96, 3), np.uint8)]
    with pytest.raises(InputError, match=r"^video: frame 2 is uint8 \(64, 96, 3\), the first is uint8 \(64, 64, 3\)"):
        model.track(iter(frames), patch_mask(0))
    with pytest.raises(InputError, match=r"^video: frame 2 is uint8 \(64, 96, 3\)"):
        model.embed(iter(frames))


# ---- 12. vidcolor.load(export_dir, embedder="torchscript") ------------------------------------------------------


def test_item12_load_an_export_by_its_format_name(tmp_path):
    import vidcolor
    from vidcolor.checkpoint import random_embedder
    from vidcolor.export import export_embedder

    net = random_embedder(0, dim=8, backbone_channels=16, head_channels=8)
    folder = export_embedder(net, tmp_path / "export", example_hw=(32, 32), format="torchscript")
    model = vidcolor.load(folder, embedder="torchscript")  # the docstring's form
    video = np.zeros((3, 32, 32, 3), np.uint8)
    feats = model.embed(video)
    assert tuple(feats.shape) == (3, 8, 4, 4)


# ---- 13. a 5000-character path in any path key ------------------------------------------------------------------


def test_item13_every_path_key_checks_a_path_too_long(tmp_path, clip, monkeypatch, capsys):
    from test_rough_edges import davis_like

    video, mask = clip
    long = "/tmp/" + "d/" * 2500 + "x"
    root = davis_like(tmp_path / "davis", num_frames=3)
    out = f"out={tmp_path / 'out'}"
    runs = {
        "mask": ["track", f"video={video}", f"mask={long}.png", "method=identity", out],
        "points": ["track-points", f"video={video}", f"points={long}.csv", "method=identity", out],
        "ckpt": ["track", f"video={video}", f"mask={mask}", f"ckpt={long}.ckpt", "device=cpu", out],
        "results": ["score-davis", f"root={root}", f"results={long}"],
        "davis.root": ["eval", "method=identity", f"davis.root={long}", f"hydra.run.dir={tmp_path / 'eval'}"],
        "data.root": ["train", f"data.root={long}", f"hydra.run.dir={tmp_path / 'train'}"],
    }
    for key, args in runs.items():
        line = error_line(cli(monkeypatch, capsys, *args), args[0])
        assert "cannot be looked up (File name too long); give a shorter or accessible path" in line, (key, line)
        assert len(line) < 600, key


# ---- 14. resuming with another architecture ---------------------------------------------------------------------


def test_item14_resume_with_another_architecture_names_the_setting(tmp_path, monkeypatch, capsys):
    import hydra
    import torch
    from test_train import compose_train, tiny_overrides

    from vidcolor.data.color import save_centroids

    centroids = save_centroids(tmp_path / "centroids.npy", np.random.default_rng(0).normal(0, 40, (16, 2)))
    cfg = compose_train(tiny_overrides(tmp_path / "a", centroids, 2))
    module = hydra.utils.instantiate(cfg.model, centroids_path=str(centroids))  # what a run of dim 8 saves
    ckpt = {
        "state_dict": module.state_dict(),
        "optimizer_states": [{}],
        "loops": {},
        "global_step": 2,
        "hyper_parameters": {"net": module.net.config},
    }
    torch.save(ckpt, tmp_path / "last.ckpt")
    args = [f"{o}" for o in tiny_overrides(tmp_path / "b", centroids, 4)] + [f"ckpt_path={tmp_path / 'last.ckpt'}"]
    line = error_line(
        cli(monkeypatch, capsys, "train", *[a.replace("model.net.dim=8", "model.net.dim=32") for a in args]), "train"
    )
    assert line.endswith(
        "last.ckpt: trained with model.net.dim=8, this run asks model.net.dim=32; resume with the "
        "checkpoint's settings (its experiment= and overrides) or start a new run without ckpt_path"
    )
    k8 = save_centroids(tmp_path / "k8.npy", np.random.default_rng(1).normal(0, 40, (8, 2)))  # other color bins
    line = error_line(cli(monkeypatch, capsys, "train", *args, "colors.k=8", f"colors.path={k8}"), "train")
    assert "criterion.centroids is (16, 2) in the checkpoint but (8, 2) in this run's model" in line, line


# ---- 15. one max_frames rule everywhere -------------------------------------------------------------------------


def test_item15_one_max_frames_rule(tmp_path, clip, monkeypatch, capsys):
    import vidcolor

    video, mask = clip
    (tmp_path / "p.csv").write_text("name,x,y\na,10,10\n")
    for bad in ("0", "-1"):
        line = error_line(
            cli(
                monkeypatch,
                capsys,
                "track-points",
                f"video={video}",
                f"points={tmp_path / 'p.csv'}",
                "method=identity",
                f"max_frames={bad}",
                f"out={tmp_path / 'out'}",
            ),
            "track-points",
        )
        assert line == f"vidcolor track-points: error: max_frames={bad}: must be an integer >= 1 (or null)", line
    assert not (tmp_path / "out" / "points.csv").exists()
    model = vidcolor.load("random")
    frames = np.zeros((4, 32, 32, 3), np.uint8)
    first = np.zeros((32, 32), np.uint8)
    first[8:16, 8:16] = 1
    for bad, shown in ((0, "0"), (-1, "-1"), ("3", "'3'"), (2.5, "2.5")):
        for call in (
            lambda bad=bad: model.track(frames, first, max_frames=bad),
            lambda bad=bad: model.track(iter(frames), first, max_frames=bad),
            lambda bad=bad: model.embed(frames, max_frames=bad),
            lambda bad=bad: model.track_points(frames, [[10.0, 10.0]], max_frames=bad),
        ):
            with pytest.raises(InputError, match=rf"^max_frames={shown}: must be an integer >= 1 \(or null\)$"):
                call()
    assert len(model.track(frames, first, max_frames=3)) == 3


# ---- 16. a whole JPEG with data after its end marker -------------------------------------------------------------


def test_item16_whole_images_with_data_after_their_end_are_whole(tmp_path):
    from test_rough_edges import truncate

    from vidcolor.io.video import is_truncated_image, iter_video

    folder = frame_folder(tmp_path / "frames", 3)
    for path in sorted(folder.glob("*.jpg")):  # a motion photo's trailer
        path.write_bytes(path.read_bytes() + b"\x00ftypmp42" + bytes(range(202)))
    assert len(list(iter_video(folder))) == 3
    png = tmp_path / "frame.png"
    from vidcolor.io.images import write_rgb

    write_rgb(png, np.zeros((8, 8, 3), np.uint8))
    png.write_bytes(png.read_bytes() + bytes(300))
    assert not is_truncated_image(png)
    cut = tmp_path / "cut.png"
    write_rgb(cut, np.random.default_rng(0).integers(0, 255, (32, 32, 3), np.uint8))
    assert is_truncated_image(truncate(folder / "00001.jpg")) and is_truncated_image(truncate(cut))


# ---- 17. option values at the edge (commands and API) ----------------------------------------------------------


def test_item17_option_values_are_checked_at_the_edge(tmp_path, clip, monkeypatch, capsys):
    import vidcolor

    video, mask = clip
    out = f"out={tmp_path / 'out'}"
    runs = [
        (
            ["track", f"video={video}", f"mask={mask}", "method=identity", "folder_fps=0", out],
            "folder_fps=0: must be a number > 0",
        ),
        (["colorize", f"video={video}", "ckpt=random", "num_colors=0", out], "num_colors=0: must be an integer >= 1"),
        (["embed-pca", f"video={video}", "ckpt=random", "clip_len=0", out], "clip_len=0: must be an integer >= 1"),
        (
            ["track-points", f"video={video}", f"points={tmp_path / 'p.csv'}", "trail=-2", out],
            "trail=-2: must be an integer >= 0",
        ),
        (
            ["track", f"video={video}", f"mask={mask}", "ckpt=random", "propagator.temperature=hot", "device=cpu", out],
            "propagator config: temperature='hot': must be a number > 0",
        ),
    ]
    for args, says in runs:
        line = error_line(cli(monkeypatch, capsys, *args), args[0])
        assert line == f"vidcolor {args[0]}: error: {says}", line
    model = vidcolor.load("random")
    frames = np.zeros((3, 32, 32, 3), np.uint8)
    first = np.zeros((32, 32), np.uint8)
    first[8:16, 8:16] = 1
    calls = [
        (lambda: model.track(None, first), r"^video=None: give a video file or frame folder path"),
        (lambda: model.track(42, first), r"^video=42: give a video file"),
        (
            lambda: model.track(frames, first, propagator={"temperature": "hot"}),
            r"^propagator config: temperature='hot': must be a number > 0$",
        ),
        (
            lambda: model.track_to(frames, first, tmp_path / "o"),
            r"^video=<array uint8 \(3, 32, 32, 3\)>: "
            r"track_to reads a video file or frame folder",
        ),
        (lambda: model.track(video, mask, folder_fps=0), r"^folder_fps=0: must be a number > 0$"),
        (lambda: model.colorize(frames, num_colors=0), r"^num_colors=0: must be an integer >= 1$"),
        (lambda: model.embed(frames, clip_len=0), r"^clip_len=0: must be an integer >= 1$"),
    ]
    for call, says in calls:
        with pytest.raises(InputError, match=says):
            call()
    assert not (tmp_path / "o").exists()


# ---- 18. a device this torch cannot run on -----------------------------------------------------------------------


def test_item18_unavailable_devices_are_one_line(tmp_path, clip, monkeypatch, capsys):
    import torch

    import vidcolor

    video, mask = clip
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)  # a CPU-only machine, whatever runs this
    for device, says in (
        ("tpu", "device=tpu: not a device torch knows; choose one of auto, cpu"),
        ("cuda", "device=cuda: this torch ("),
    ):
        line = error_line(
            cli(
                monkeypatch,
                capsys,
                "track",
                f"video={video}",
                f"mask={mask}",
                "ckpt=random",
                f"device={device}",
                f"out={tmp_path / 'out'}",
            ),
            "track",
        )
        assert line.startswith(f"vidcolor track: error: {says}") and line.endswith("choose one of auto, cpu"), line
        with pytest.raises(InputError, match=rf"^device={device}: "):
            vidcolor.load("random", device=device)
    assert vidcolor.load("random", device="cpu") is not None


# ---- 19. colorize with no reference, or float references ---------------------------------------------------------


def test_item19_colorize_needs_real_references(tmp_path):
    import vidcolor

    model = vidcolor.load("random")
    frames = np.random.default_rng(0).integers(0, 255, (3, 32, 32, 3), np.uint8)
    with pytest.raises(InputError, match=r"reference_frames=\[\] must be a list of frame indices in 0\.\.2"):
        model.colorize(frames, {})
    with pytest.raises(
        InputError,
        match=r"^reference_frames\[0\]: a reference is a uint8 H W 3 RGB image .* got "
        r"float32 \(32, 32, 3\)$",
    ):
        model.colorize(frames, {0: frames[0].astype(np.float32) / 255})
    with pytest.raises(InputError, match=r"^reference_frames\[1\]: .* got uint8 \(16, 16, 3\)$"):
        model.colorize(frames, {1: frames[0, :16, :16]})
    assert model.colorize(frames, {0: frames[0]}).shape == frames.shape


# ---- 20. unknown fields of an embedder mapping --------------------------------------------------------------------


def test_item20_unknown_embedder_fields_are_refused():
    import vidcolor

    with pytest.raises(
        InputError,
        match=r"^embedder fields \['layer', 'strid'\] are not known for embedder=module; "
        r"choose among input, layers, mean, net, output, std, stride, weights$",
    ):
        vidcolor.load(embedder={"kind": "module", "net": {"_target_": "torch.nn.Identity"}, "layer": ["x"], "strid": 4})
    with pytest.raises(InputError, match=r"^embedder fields \['sed'\] are not known for embedder=random"):
        vidcolor.load(embedder={"kind": "random", "sed": 3})


# ---- 21. temporaries of killed runs -------------------------------------------------------------------------------


def dead_pid() -> int:
    """The pid of a process that has ended."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_item21_a_later_run_removes_the_temporaries_of_dead_runs(tmp_path, clip, monkeypatch, capsys):
    import torch

    from vidcolor.lit.checkpointing import AtomicCheckpointIO

    dead, live = dead_pid(), os.getppid()
    ckpts = tmp_path / "checkpoints"
    ckpts.mkdir()
    (ckpts / f".last.tmp-{dead}.ckpt").write_bytes(b"PK half a checkpoint")
    (ckpts / f".last.tmp-{live}.ckpt").write_bytes(b"PK a live run's")  # another run, still going
    AtomicCheckpointIO().save_checkpoint({"global_step": 1}, ckpts / "last.ckpt")
    assert sorted(p.name for p in ckpts.iterdir()) == [f".last.tmp-{live}.ckpt", "last.ckpt"]
    assert torch.load(ckpts / "last.ckpt", weights_only=True)["global_step"] == 1
    video, mask = clip
    out = tmp_path / "out"
    (out / f".masks.partial-{dead}").mkdir(parents=True)
    (out / f".masks.partial-{dead}" / "00000.png").write_bytes(b"half")
    (out / f".overlay.tmp-{dead}.mp4").write_bytes(b"half")
    status, _ = cli(monkeypatch, capsys, "track", f"video={video}", f"mask={mask}", "method=identity", f"out={out}")
    assert status == 0 and not list(out.glob(f".*-{dead}*"))
    assert len(list((out / "masks").glob("*.png"))) == 6


# ---- 22. a file name holding ${x} -----------------------------------------------------------------------------------


def test_item22_a_file_name_with_an_interpolation_says_how_to_escape_it(tmp_path, monkeypatch, capsys):
    import vidcolor
    from vidcolor.errors import CheckpointError

    video = tmp_path / "clip${x}.mp4"
    for given in (f"video={video}", f'video="{video}"'):
        line = error_line(
            cli(monkeypatch, capsys, "track", given, "method=identity", f"out={tmp_path / 'out'}"), "track"
        )
        assert line == (
            "vidcolor track: error: video: Interpolation key 'x' not found: a ${...} in a value is read as "
            "an interpolation; to keep a literal ${ (a file name), escape it as \\${, e.g. "
            "'video=/data/clip\\${x}.mp4'"
        ), line
    escaped = str(video).replace("${", "\\${")
    line = error_line(
        cli(monkeypatch, capsys, "track", f"video={escaped}", "method=identity", f"out={tmp_path / 'out'}"), "track"
    )
    assert line.startswith(f"vidcolor track: error: {video}: ")  # the escape works: the file's own name
    with pytest.raises(CheckpointError, match=r"clip\$\{x\}.ckpt: checkpoint not found"):
        vidcolor.load(tmp_path / "clip${x}.ckpt")


# ---- 23. the training-video index in the user's cache folder, never in the data -------------------------------


def test_item23_the_video_index_is_cached_outside_the_data_root(tmp_path, monkeypatch):
    from synthetic import make_kinetics_root

    from vidcolor.data.index import build_index

    make_kinetics_root(tmp_path / "data", num_videos=2, num_frames=8)
    before = listing(tmp_path / "data")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    index = build_index(tmp_path / "data" / "train")
    assert len(index.videos) == 2 and listing(tmp_path / "data") == before  # nothing written into the data
    assert index.cache_path.parent == tmp_path / "xdg" / "vidcolor" and index.cache_path.is_file()
    (tmp_path / "data").chmod(0o555)  # a read-only data folder works too
    try:
        assert len(build_index(tmp_path / "data" / "train").videos) == 2
    finally:
        (tmp_path / "data").chmod(0o755)
