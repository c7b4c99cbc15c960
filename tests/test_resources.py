"""`vidcolor.resources.sample_dir`: the bundled sample, from the package data (a wheel) or the checkout, absolute
(the README's quick start runs from any folder); neither: one InputError naming both places."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from vidcolor import resources
from vidcolor.errors import InputError


def test_sample_dir_is_the_checkouts_absolute_path_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    found = Path(resources.sample_dir())
    assert found.is_absolute() and (found / "davis" / "Annotations" / "480p" / "dog" / "00000.png").is_file()
    assert found == resources.CHECKOUT_ROOT / "assets" / "sample" or found == resources.PACKAGE_DIR / "sample"


def test_sample_dir_prefers_the_package_data_and_names_both_places(tmp_path, monkeypatch):
    monkeypatch.setattr(resources, "PACKAGE_DIR", tmp_path / "site-packages" / "vidcolor")
    monkeypatch.setattr(resources, "CHECKOUT_ROOT", tmp_path / "checkout")
    with pytest.raises(InputError) as err:
        resources.sample_dir()
    assert str(tmp_path / "site-packages" / "vidcolor" / "sample") in str(err.value)
    assert str(tmp_path / "checkout" / "assets" / "sample") in str(err.value) and "\n" not in str(err.value)
    for place in (tmp_path / "checkout" / "assets" / "sample", tmp_path / "site-packages" / "vidcolor" / "sample"):
        os.makedirs(place / "davis")
        assert resources.sample_dir() == str(place)  # the package's wins once there
