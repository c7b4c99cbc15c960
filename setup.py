"""Build hook: a wheel carries the shipped model and the DAVIS sample as package data (vidcolor.resources).

The repository keeps them under assets/models/cpu_track/ and assets/sample/ (davis/ and its LICENSE.md); a wheel
built from it gets copies under vidcolor/models/cpu_track/ and vidcolor/sample/. The Hydra configs need no hook:
they are package data already (src/vidcolor/conf/, pyproject.toml's package-data). An editable install copies
nothing: it runs from the checkout, whose folders vidcolor.resources finds directly. Everything else is in
pyproject.toml.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
MODEL = ROOT / "assets" / "models" / "cpu_track"
MODEL_FILES = ("model.ckpt", "card.md", "card.json")
SAMPLE = ROOT / "assets" / "sample"
SAMPLE_PARTS = ("davis", "LICENSE.md")  # the README's quick start reads davis/ (3.8 MB); kinetics/ stays out


class build_py_with_data(build_py):  # noqa: N801 - setuptools' command naming
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        package = Path(self.build_lib) / "vidcolor"
        (package / "models" / "cpu_track").mkdir(parents=True, exist_ok=True)
        for name in MODEL_FILES:
            if (MODEL / name).is_file():
                shutil.copy2(MODEL / name, package / "models" / "cpu_track" / name)
        for name in SAMPLE_PARTS:
            source, dest = SAMPLE / name, package / "sample" / name
            if source.is_dir():
                shutil.copytree(source, dest, dirs_exist_ok=True)
            elif source.is_file():
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(source, dest)


setup(cmdclass={"build_py": build_py_with_data})
