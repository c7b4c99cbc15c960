"""What a hostile user finds at the edges: run folders that cannot be made, full disks at checkpoint time, long and
non-ASCII paths, stale folder results, scores of nothing, Ctrl-C, truncated frames. Each is one line on stderr
(exit 2; Ctrl-C: 130) and nothing half-written, or an honest record."""

from __future__ import annotations

import errno
import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from synthetic import make_moving_texture_video, moving_texture_frames
from test_cli import TINY_NET, compose_track, davis_root, patch_mask, vidcolor  # noqa: F401 (fixture)
from test_train import centroids_file, compose_train, tiny_overrides  # noqa: F401 (fixture)

from vidcolor.errors import CheckpointError, InputError
from vidcolor.io.images import write_label_png, write_rgb

SHIFT, PATCH, START = (2, 1), 16, (8, 8)


def cli(monkeypatch, capsys, command: str, *args) -> tuple[int, list[str]]:
    """Run ``vidcolor <command> args`` in this process, as the console script does (dispatcher, Hydra's main):
    (exit status, stderr lines)."""
    import vidcolor.cli
    from vidcolor.cli.main import main

    monkeypatch.setattr(sys, "argv", ["vidcolor", command, *map(str, args)])
    monkeypatch.setattr(vidcolor.cli, "PROG", None)
    capsys.readouterr()
    # Hydra configures logging for its run (handlers on this test's captured streams): put it back afterwards
    loggers = [logging.getLogger(), logging.getLogger("hydra")]
    saved = [(lg, lg.handlers[:], lg.level, lg.propagate) for lg in loggers]
    try:
        main()
        code = 0
    except SystemExit as exit_:
        code = exit_.code
    except KeyboardInterrupt:  # Ctrl-C that escaped the command: a failure of this test, not of the session
        code = "KeyboardInterrupt"
    finally:
        for lg, handlers, level, propagate in saved:
            for h in lg.handlers:
                if h not in handlers:
                    h.close()
            lg.handlers[:], lg.level, lg.propagate = handlers, level, propagate
    lines = [ln for ln in capsys.readouterr().err.replace("\r", "\n").splitlines() if ln.startswith("vidcolor ")]
    return code, lines


def error_line(result: tuple[int, list[str]], prog: str, code: int = 2) -> str:
    """The single line of a command that failed as a user error should; returns it."""
    status, lines = result
    assert status == code and len(lines) == 1, (status, lines)
    assert lines[0].startswith(f"vidcolor {prog}: ")
    return lines[0]


def one_line(res: subprocess.CompletedProcess, prog: str, code: int = 2) -> str:
    """The single stderr line of a command that failed as a user error should; returns it."""
    assert res.returncode == code, res.stderr[-3000:]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr[-3000:]
    assert lines[0].startswith(f"vidcolor {prog}: ") and "Traceback" not in res.stdout + res.stderr
    return lines[0]


@pytest.fixture
def clip(tmp_path):
    """A 6-frame 64x64 video and its first-frame mask."""
    video, _ = make_moving_texture_video(
        tmp_path / "clip.mp4", num_frames=6, shift_xy=SHIFT, patch=PATCH, start_xy=START
    )
    write_label_png(tmp_path / "first.png", patch_mask(0))
    return video, tmp_path / "first.png"


def frame_folder(folder: Path, num_frames: int, seed: int = 0) -> Path:
    frames, _ = moving_texture_frames(num_frames, SHIFT, (64, 64), PATCH, START, seed=seed)
    for t, frame in enumerate(frames):
        write_rgb(folder / f"{t:05d}.jpg", frame)
    return folder


def davis_like(root: Path, seqs=("alpha", "beta"), num_frames=5) -> Path:
    """A DAVIS-layout root for `track` (frames and first-frame masks)."""
    for i, seq in enumerate(seqs):
        frame_folder(root / "JPEGImages" / "480p" / seq, num_frames, seed=i)
        write_label_png(root / "Annotations" / "480p" / seq / "00000.png", patch_mask(0))
    return root


# ---- 1. a run folder that cannot be made ------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["train", "eval", "colorize", "embed-pca", "colorize-long-name"])
def test_a_run_folder_that_cannot_be_made_is_one_line(tmp_path, monkeypatch, capsys, command):
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    folder = tmp_path / ("x" * 300) if command.endswith("long-name") else a_file / "sub"
    args = {
        "train": ["train", f"hydra.run.dir={folder}"],
        "eval": ["eval", f"hydra.run.dir={folder}"],
        "colorize": ["colorize", "video=v.mp4", f"out={folder}"],
        "embed-pca": ["embed-pca", "video=v.mp4", f"out={folder}"],
        "colorize-long-name": ["colorize", "video=v.mp4", f"out={folder}"],
    }[command]
    line = error_line(cli(monkeypatch, capsys, *args), args[0])
    assert f"error: {folder}: cannot write" in line


def test_a_run_folder_that_cannot_be_made_is_one_line_from_the_console_script(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    line = one_line(vidcolor("eval", f"hydra.run.dir={a_file / 'sub'}"), "eval")
    assert f"error: {a_file / 'sub'}: cannot write (Not a directory)" in line


def test_track_with_out_needs_no_writable_working_directory(tmp_path, clip, monkeypatch, capsys):
    video, mask = clip
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    (cwd / "outputs").write_text("a file where Hydra's default run folders would go")
    monkeypatch.chdir(cwd)
    status, _ = cli(
        monkeypatch, capsys, "track", f"video={video}", f"mask={mask}", "method=identity", f"out={tmp_path / 'out'}"
    )
    assert status == 0 and len(list((tmp_path / "out" / "masks").glob("*.png"))) == 6
    line = error_line(cli(monkeypatch, capsys, "track", f"video={video}", f"mask={mask}", "method=identity"), "track")
    assert "outputs/track/" in line and "cannot write" in line  # no out=: the default folder is named


def test_a_missing_mandatory_out_is_one_line(monkeypatch, capsys):
    line = error_line(cli(monkeypatch, capsys, "colorize", "video=v.mp4"), "colorize")
    assert "out=??? is required" in line


# ---- 2. disk full when train saves a checkpoint ------------------------------------------------------------------


def test_disk_full_at_checkpoint_save_is_one_line_and_keeps_last_ckpt(tmp_path, centroids_file, monkeypatch, capsys):
    from vidcolor.cli import user_errors
    from vidcolor.cli.train import train

    run = tmp_path / "run"
    real_save, saves = torch.save, []

    def full_disk(obj, f, *args, **kwargs):
        if not isinstance(f, (str, os.PathLike)):
            return real_save(obj, f, *args, **kwargs)  # serialising to measure: no disk
        saves.append(f)
        if len(saves) == 1:
            return real_save(obj, f, *args, **kwargs)  # step 2: last.ckpt written
        Path(f).write_bytes(b"PK\x03\x04 the first half of a checkpoint")  # step 4: the disk fills up mid-write
        raise RuntimeError("[enforce fail at inline_container.cc:603] . unexpected pos 4096 vs 2048")

    monkeypatch.setattr(torch, "save", full_disk)
    cfg = compose_train(tiny_overrides(run, centroids_file, 6, ["~logger"]))
    with pytest.raises(SystemExit) as exit_:
        user_errors(train)(cfg)
    monkeypatch.setattr(torch, "save", real_save)
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    last = run / "checkpoints" / "last.ckpt"
    assert len(lines) == 1 and f"error: {last}: cannot save the checkpoint" in lines[-1], lines
    assert "MiB" in lines[0] and "needs" in lines[0] and "previous last.ckpt is kept" in lines[0]
    assert torch.load(last, weights_only=True)["global_step"] == 2  # the previous one, whole
    assert sorted(p.name for p in last.parent.iterdir()) == ["last.ckpt"]  # no temporary left


def test_checkpoint_io_turns_enospc_into_one_input_error(tmp_path, monkeypatch):
    from vidcolor.lit.checkpointing import AtomicCheckpointIO

    io = AtomicCheckpointIO()
    target = tmp_path / "last.ckpt"
    io.save_checkpoint({"global_step": 1}, target)
    real_save = torch.save

    def enospc(obj, f, *args, **kwargs):
        if not isinstance(f, (str, os.PathLike)):
            return real_save(obj, f, *args, **kwargs)
        Path(f).write_bytes(b"PK\x03\x04 half")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(torch, "save", enospc)
    with pytest.raises(
        InputError,
        match=r"last.ckpt: cannot save the checkpoint \(No space left on device\): it "
        r"needs [0-9.]+ MiB",
    ):
        io.save_checkpoint({"global_step": 2, "w": torch.zeros(1000)}, target)
    monkeypatch.setattr(torch, "save", real_save)
    assert torch.load(target, weights_only=True)["global_step"] == 1
    assert [p.name for p in tmp_path.iterdir()] == ["last.ckpt"]


# ---- 3. temporary-file cleanup never masks the first error -------------------------------------------------------


def test_score_davis_out_name_too_long_is_one_line(tmp_path, davis_root, monkeypatch, capsys):
    out = tmp_path / ("m" * 300 + ".json")
    line = error_line(
        cli(
            monkeypatch,
            capsys,
            "score-davis",
            f"root={davis_root}",
            f"results={davis_root / 'Annotations' / '480p'}",
            f"out={out}",
        ),
        "score-davis",
    )
    assert line.startswith(f"vidcolor score-davis: error: {out}: cannot write (File name too long)")
    assert "Traceback" not in capsys.readouterr().err


def test_atomic_cleanup_failure_never_masks_the_first_error(tmp_path, monkeypatch):
    from vidcolor.io.atomic import atomic_dir, atomic_path

    broken, real = [], {name: getattr(Path, name) for name in ("exists", "is_dir", "unlink")}

    def failing(name):
        def method(self, *args, **kwargs):
            if broken:  # the file system fails on the temporary name too (e.g. a name too long)
                raise OSError(errno.ENAMETOOLONG, "File name too long", str(self))
            return real[name](self, *args, **kwargs)

        return method

    for name in real:
        monkeypatch.setattr(Path, name, failing(name))
    for writer in (atomic_path, atomic_dir):
        broken.clear()
        with pytest.raises(InputError, match="^the first error$"), writer(tmp_path / "out.json"):
            broken.append(1)
            raise InputError("the first error")


# ---- 4. a path too long for the system ---------------------------------------------------------------------------


def test_track_video_path_too_long_is_one_line(tmp_path, monkeypatch, capsys):
    video = "/tmp/" + "d/" * 2500 + "v.mp4"
    line = error_line(
        cli(monkeypatch, capsys, "track", f"video={video}", "method=identity", f"out={tmp_path / 'out'}"), "track"
    )
    assert "cannot be looked up (File name too long)" in line and "(5010 characters)" in line
    assert len(line) < 600  # the path is shortened in the line


# ---- 5. reference_frames that are not frame indices ---------------------------------------------------------------


def test_colorize_reference_frames_not_indices_is_one_line(tmp_path, clip):
    from test_colorize import compose_colorize

    from vidcolor.cli.colorize import run

    video, _ = clip
    for value in ("[a]", "[1.5]", "[]", "[0,6]"):
        with pytest.raises(InputError, match=r"reference_frames=.* must be a list of frame indices in 0\.\.5"):
            run(
                compose_colorize(
                    [
                        f"video={video}",
                        f"out={tmp_path / 'out'}",
                        "ckpt=random",
                        *TINY_NET,
                        f"reference_frames={value}",
                        "device=cpu",
                        "progress=false",
                    ]
                )
            )
    assert not (tmp_path / "out" / "colorized.mp4").exists()


# ---- 6. a folder rerun with other settings ----------------------------------------------------------------------


def test_folder_rerun_with_other_settings_stops_then_overwrite_redoes(tmp_path):
    from vidcolor.cli.track import run
    from vidcolor.tasks.videos import read_done

    root, out = davis_like(tmp_path / "davis", num_frames=5), tmp_path / "out"
    first = [f"video={root}", "method=identity", f"out={out}"]
    assert run(compose_track([*first, "max_frames=3"])).done == ["alpha", "beta"]
    stamp = (out / "alpha" / "done.json").stat().st_mtime_ns
    with pytest.raises(InputError) as err:
        run(compose_track([*first, "max_frames=4"]))
    assert str(err.value).startswith(
        f"{out / 'alpha' / 'done.json'}: finished with max_frames=3, this run asks "
        "max_frames=4 (2 of 2 videos were done with other settings); rerun with "
        "overwrite=true"
    )
    assert (out / "alpha" / "done.json").stat().st_mtime_ns == stamp  # nothing touched
    report = run(compose_track([*first, "max_frames=4", "overwrite=true"]))
    assert report.done == report.redone == ["alpha", "beta"] and not report.skipped
    assert read_done(out / "alpha")["frames"] == 4 and len(list((out / "alpha" / "masks").glob("*.png"))) == 4
    assert run(compose_track([*first, "max_frames=4"])).skipped == ["alpha", "beta"]  # same settings: skipped


def test_folder_rerun_names_a_changed_propagator_setting(tmp_path):
    from vidcolor.tasks.videos import settings_differences

    old = {"method": "pointer", "max_frames": None, "propagator": {"window": 3, "temperature": 0.05}}
    new = {"method": "pointer", "max_frames": None, "propagator": {"window": 3, "temperature": 0.5}}
    assert settings_differences(old, old) == []
    assert settings_differences(old, new) == [("propagator.temperature", 0.05, 0.5)]
    assert settings_differences({}, new)[0] == ("method", "(not recorded)", "pointer")  # older runs: unknown


# ---- 7. no score is not a zero ------------------------------------------------------------------------------------


def test_colorize_with_every_frame_a_reference_writes_no_score(tmp_path, capsys):
    from test_colorize import compose_colorize, tiny_color_video

    from vidcolor.cli.colorize import run

    frames = tiny_color_video(tmp_path / "video")
    out = tmp_path / "out"
    every = "[" + ",".join(str(t) for t in range(len(frames))) + "]"
    run(
        compose_colorize(
            [
                f"video={tmp_path / 'video'}",
                "ckpt=random",
                f"out={out}",
                *TINY_NET,
                "progress=false",
                "device=cpu",
                f"reference_frames={every}",
            ]
        )
    )
    saved = json.loads((out / "color_error.json").read_text())
    assert saved["in_color"] and saved["color_error_mean"] is None
    assert "no frame to score" in capsys.readouterr().out


# ---- 8. Ctrl-C ------------------------------------------------------------------------------------------------------


def test_ctrl_c_is_one_line_exit_130(capsys):
    from vidcolor.cli import user_errors
    from vidcolor.errors import Interrupted

    def long_command(exc):
        raise exc

    for exc, text in (
        (KeyboardInterrupt(), "interrupted; rerun to resume"),
        (Interrupted("interrupted at step 3; resume with ckpt_path=x"), "resume with ckpt_path=x"),
    ):
        with pytest.raises(SystemExit) as exit_:
            user_errors(long_command)(exc)
        assert exit_.value.code == 130
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and lines[0].endswith(text)


def test_ctrl_c_during_a_folder_track_is_one_line_and_a_rerun_resumes(tmp_path, monkeypatch, capsys):
    import vidcolor.tasks.videos as videos

    root, out = davis_like(tmp_path / "davis", seqs=("alpha", "beta"), num_frames=5), tmp_path / "out"
    real, written = videos.write_result, []

    def ctrl_c(*args, **kwargs):
        written.append(args)
        if len(written) == 8:  # frame 3 of beta
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(videos, "write_result", ctrl_c)
    line = error_line(
        cli(monkeypatch, capsys, "track", f"video={root}", "method=identity", f"out={out}"), "track", code=130
    )
    assert line == "vidcolor track: interrupted; rerun to resume"
    assert (out / "alpha" / "done.json").is_file() and not (out / "beta").exists()
    assert not list(out.glob(".*partial*"))  # nothing half-written left
    monkeypatch.setattr(videos, "write_result", real)
    status, _ = cli(monkeypatch, capsys, "track", f"video={root}", "method=identity", f"out={out}")
    assert status == 0 and json.loads((out / "summary.json").read_text())["skipped"] == ["alpha"]


@pytest.mark.slow
def test_sigint_to_a_folder_track_process_is_one_line_exit_130(tmp_path):
    root, out = tmp_path / "davis", tmp_path / "out"
    frame_folder(root / "JPEGImages" / "480p" / "alpha", 1)
    first = root / "JPEGImages" / "480p" / "alpha" / "00000.jpg"
    for t in range(1, 600):  # a long video, quickly made
        (first.parent / f"{t:05d}.jpg").write_bytes(first.read_bytes())
    write_label_png(root / "Annotations" / "480p" / "alpha" / "00000.png", patch_mask(0))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    exe = str(Path(sys.executable).with_name("vidcolor"))
    proc = subprocess.Popen(
        [exe, "track", f"video={root}", "method=identity", f"out={out}"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not list(out.glob(".alpha.partial-*")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)  # Ctrl-C while alpha is half-written
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr[-3000:]
    lines = [line for line in stderr.replace("\r", "\n").splitlines() if line.startswith("vidcolor track:")]
    assert lines == ["vidcolor track: interrupted; rerun to resume"] and "Traceback" not in stderr
    assert not list(out.glob(".*partial*")) and not (out / "alpha").exists()


class CtrlCAt:
    """A Lightning callback that presses Ctrl-C after training step `step`."""

    def __new__(cls, step: int):
        import lightning as L

        class _CtrlC(L.Callback):
            def on_train_batch_end(self, trainer, *args):
                if trainer.global_step >= step:
                    raise KeyboardInterrupt

        return _CtrlC()


def test_ctrl_c_during_train_says_where_to_resume(tmp_path, centroids_file, capsys):
    from vidcolor.cli import user_errors
    from vidcolor.cli.train import train

    run = tmp_path / "run"
    cfg = compose_train(
        tiny_overrides(
            run,
            centroids_file,
            8,
            ["~logger", f"+callbacks.ctrl_c._target_={__name__}.CtrlCAt", "+callbacks.ctrl_c.step=3"],
        )
    )
    handler = signal.getsignal(signal.SIGINT)
    try:
        with pytest.raises(SystemExit) as exit_:
            user_errors(train)(cfg)
    finally:
        signal.signal(signal.SIGINT, handler)  # Lightning ignores SIGINT after one
    assert exit_.value.code == 130
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[-1].endswith(f"interrupted at step 3; resume with ckpt_path={run / 'checkpoints' / 'last.ckpt'}")
    assert "Traceback" not in "\n".join(lines)


# ---- 9. max_frames=0 ----------------------------------------------------------------------------------------------


def test_track_max_frames_0_says_it_must_be_at_least_1(tmp_path, clip):
    from vidcolor.cli.track import run

    video, mask = clip
    for video_arg, mask_arg in ((video, [f"mask={mask}"]), (davis_like(tmp_path / "davis"), [])):
        with pytest.raises(InputError, match=r"^max_frames=0: must be an integer >= 1"):
            run(
                compose_track(
                    [f"video={video_arg}", *mask_arg, "method=identity", "max_frames=0", f"out={tmp_path / 'out'}"]
                )
            )
    assert not (tmp_path / "out" / "masks").exists()


# ---- 10. non-ASCII paths ------------------------------------------------------------------------------------------


def test_non_ascii_path_shows_the_quoting_that_works(tmp_path, monkeypatch, capsys):
    video = tmp_path / "vidéo_日本.mp4"
    line = error_line(cli(monkeypatch, capsys, "track", f"video={video}", "method=identity"), "track")
    assert line == (
        f"vidcolor track: error: video={video}: Hydra's override grammar cannot read non-ASCII letters "
        f"""unquoted; quote the value: 'video="{video}"'"""
    )
    assert compose_track([f'video="{video}"', "method=identity"]).video == str(video)  # the quoting works


def test_check_overrides_leaves_ascii_and_quoted_arguments_to_hydra():
    from vidcolor.cli.guards import check_overrides

    check_overrides(["video=/a b/c.mp4", 'video="/données/x.mp4"', "-m", "tasks=[davis", "+net.dim=8"])
    with pytest.raises(InputError, match=r"""^mask=/d/été.png: .* quote the value: 'mask="/d/été.png"'$"""):
        check_overrides(["method=identity", "mask=/d/été.png"])


# ---- 11. eval on a DAVIS root without ImageSets/ -----------------------------------------------------------------


def test_eval_without_imagesets_warns_and_records_the_sequences(tmp_path, davis_root, caplog):
    import logging
    import shutil

    from vidcolor.cli.evaluate import run
    from vidcolor.config import compose

    shutil.rmtree(davis_root / "ImageSets")
    out = tmp_path / "run"
    cfg = compose(
        "eval",
        overrides=[
            "method=identity",
            f"davis.root={davis_root}",
            "progress=false",
            "davis.overlays=false",
            f"paths.output_dir={out}",
        ],
    )
    with caplog.at_level(logging.WARNING):
        run(cfg)
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warned) == 1 and "no ImageSets/2017/val.txt" in warned[0] and "not split 'val'" in warned[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["davis_sequences"] == {
        "names": ["alpha", "beta"],
        "why": "no ImageSets/2017/val.txt: every sequence folder",
    }


def test_eval_split_file_missing_under_imagesets_is_one_error(davis_root):
    from vidcolor.cli.evaluate import davis_selection
    from vidcolor.config import compose

    cfg = compose("eval", overrides=[f"davis.root={davis_root}", "davis.split=train"])
    val = compose("eval", overrides=[f"davis.root={davis_root}"])
    assert davis_selection(val) == {"names": ["alpha", "beta"], "why": "ImageSets/2017/val.txt"}
    with pytest.raises(
        InputError,
        match=r"train.txt: not found, so split 'train' cannot be told; choose "
        r"davis.split from val",
    ):
        davis_selection(cfg)


# ---- 12. a truncated JPEG frame -----------------------------------------------------------------------------------


def truncate(path: Path) -> Path:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def test_truncated_jpeg_is_a_named_error_in_track(tmp_path, capfd):
    from vidcolor.cli.track import run
    from vidcolor.io.video import iter_video

    folder = frame_folder(tmp_path / "frames", 5)
    bad = truncate(folder / "00002.jpg")
    with pytest.raises(InputError, match=r"00002.jpg: truncated frame image"):
        list(iter_video(folder))
    write_label_png(tmp_path / "first.png", patch_mask(0))
    with pytest.raises(InputError, match=rf"^{bad}: truncated frame image"):
        run(
            compose_track(
                [f"video={folder}", f"mask={tmp_path / 'first.png'}", "method=identity", f"out={tmp_path / 'out'}"]
            )
        )
    assert "Premature end" not in capfd.readouterr().err  # not half-decoded
    assert not (tmp_path / "out" / "masks").exists()


def test_truncated_jpeg_is_a_counted_named_skip_in_training(tmp_path):
    from vidcolor.data import clips as C
    from vidcolor.data import index as I

    good = I.probe(frame_folder(tmp_path / "good", 12, seed=1), folder_fps=6.0)
    folder = frame_folder(tmp_path / "bad", 12)
    for t in range(1, 12):
        truncate(folder / f"{t:05d}.jpg")  # the first frame is whole: indexed
    bad = I.probe(folder, folder_fps=6.0)
    ds = C.ClipDataset([bad, good], num_clips=6, size=32, folder_fps=6.0)
    with pytest.warns(I.SkippedVideoWarning, match=r"bad/000\d\d.jpg: truncated frame image"):
        items = [ds[k] for k in range(6)]
    assert all(int(it["video_idx"]) == 1 for it in items) and ds.num_failures >= 1


# ---- 13. ckpt=<an empty folder> -----------------------------------------------------------------------------------


def test_ckpt_folder_without_checkpoint_says_so(tmp_path):
    import vidcolor

    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(CheckpointError, match=r"empty: the folder holds no checkpoint or export"):
        vidcolor.load(str(empty))
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "last.ckpt").write_bytes(b"")
    with pytest.raises(CheckpointError, match=r"run: a folder, not a checkpoint .* ckpt=.*checkpoints/last.ckpt"):
        vidcolor.load(str(run))
