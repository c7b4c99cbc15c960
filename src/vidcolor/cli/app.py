"""`vidcolor app`: the local web page (vidcolor/app/page.py) over the folders given in conf/app.yaml."""

# Function-local imports: gradio (the optional [app] extra) only when the app starts.

from __future__ import annotations

import logging
import os
from pathlib import Path

from omegaconf import DictConfig, ListConfig

from vidcolor.cli import hydra_command
from vidcolor.errors import InputError
from vidcolor.io.atomic import writable_dir

log = logging.getLogger(__name__)


def folders(value) -> list[Path]:
    """One folder or a list of them (config), as absolute paths."""
    if value is None:
        return []
    items = list(value) if isinstance(value, (list, tuple, ListConfig)) else [value]
    return [Path(str(v)).resolve() for v in items if v]


def config(cfg: DictConfig):
    """The page's AppConfig from conf/app.yaml; uploads go to <out>/uploads (Gradio's upload area)."""
    from vidcolor.app.page import AppConfig

    work = writable_dir(Path(cfg.out).resolve())
    videos = folders(cfg.app.videos)
    if videos and not videos[0].is_dir():
        raise InputError(f"{videos[0]}: app.videos folder not found; give a folder of videos or a DAVIS root")
    return AppConfig(
        work=work,
        upload=writable_dir(work / "uploads"),
        videos=videos[0] if videos else None,
        runs=folders(cfg.app.runs),
        models=folders(cfg.app.models),
        max_frames=int(cfg.app.max_frames),
        davis_resolution=str(cfg.app.davis_resolution),
    )


def run(cfg: DictConfig, block: bool = True):
    app_config = config(cfg)
    os.environ["GRADIO_TEMP_DIR"] = str(app_config.upload)  # before gradio is imported: its upload area
    os.environ["GRADIO_ANALYTICS_ENABLED"] = "False"  # nothing leaves the machine
    try:
        from vidcolor.app.page import build
    except ModuleNotFoundError as err:
        raise InputError(f"the app needs gradio ({err.name} is missing): pip install -e '.[app]'") from err
    page = build(app_config)
    page.launch(
        server_name=str(cfg.app.host),
        server_port=int(cfg.app.port),
        inbrowser=bool(cfg.app.open_browser),
        share=False,
        show_error=False,
        allowed_paths=[str(app_config.work)],
        prevent_thread_lock=not block,
        quiet=False,
    )
    return page


main = hydra_command(run, "app")


if __name__ == "__main__":
    main()
