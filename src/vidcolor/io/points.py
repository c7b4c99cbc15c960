"""Query points of `vidcolor track-points`: read the first frame's points, write the tracks (atomic).

Input, (x, y) pixels of the first frame as read (0-based, x to the right, y down), named or numbered:
  * JSON: ``[{"name": "nose", "x": 12.5, "y": 40}, ...]``, ``{"points": [...]}`` or ``{"nose": [12.5, 40], ...}``;
  * CSV with a header holding ``x`` and ``y`` (and optionally ``name``): one point per row.
Output: ``points.csv`` (frame, name, x, y, visible, score: one row per frame and point) and ``points.json``
(``{"names": [...], "frames": [{"frame": t, "x": [...], "y": [...], "score": [...]}]}``, null for NaN).
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path, write_strict_json
from vidcolor.io.paths import input_path


def _number(value, path: Path, where: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{path}: {where}: {value!r} is not a number; give x and y in pixels") from None
    if not math.isfinite(out):
        raise InputError(f"{path}: {where}: {value!r} is not a finite number")
    return out


def read_points(path: str | os.PathLike) -> tuple[list[str], np.ndarray]:
    """(names, ``float64 J 2`` (x, y) px) from a .json or .csv file (module docstring)."""
    path = input_path(path)
    if not path.is_file():
        raise InputError(f"{path}: points file not found; give a .json or .csv of first-frame (x, y) pixels")
    text = path.read_text(encoding="utf-8", errors="replace")
    if not text.strip():
        raise InputError(f"{path}: the points file is empty; give at least one (x, y)")
    rows: list[tuple[str, float, float]] = []
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise InputError(f"{path}: not valid JSON ({err.msg}, line {err.lineno})") from None
        if isinstance(data, dict) and "points" in data:
            data = data["points"]
        if isinstance(data, dict):  # {"name": [x, y]}
            items = [
                {"name": k, "x": v[0], "y": v[1]} if isinstance(v, (list, tuple)) and len(v) == 2 else None
                for k, v in data.items()
            ]
        elif isinstance(data, list):
            items = data
        else:
            items = [None]
        for i, item in enumerate(items):
            if not isinstance(item, dict) or "x" not in item or "y" not in item:
                raise InputError(f"{path}: point {i} has no x and y; expected a list of {{'name', 'x', 'y'}}")
            rows.append(
                (
                    str(item.get("name", i)),
                    _number(item["x"], path, f"point {i} x"),
                    _number(item["y"], path, f"point {i} y"),
                )
            )
    elif path.suffix.lower() == ".csv":
        reader = csv.DictReader(text.splitlines())
        fields = [f.strip().lower() for f in (reader.fieldnames or [])]
        if "x" not in fields or "y" not in fields:
            raise InputError(
                f"{path}: the CSV header {reader.fieldnames} has no x and y columns; write a header line 'name,x,y'"
            )
        for i, row in enumerate(reader):
            row = {k.strip().lower(): v for k, v in row.items() if k is not None}
            name = (row.get("name") or "").strip() or str(i)
            rows.append((name, _number(row["x"], path, f"row {i + 2} x"), _number(row["y"], path, f"row {i + 2} y")))
    else:
        raise InputError(f"{path}: unknown points format {path.suffix!r}; use .json or .csv")
    if not rows:
        raise InputError(f"{path}: no points in the file; give at least one (x, y)")
    names = [r[0] for r in rows]
    if len(set(names)) != len(names):
        raise InputError(f"{path}: point names repeat ({sorted({n for n in names if names.count(n) > 1})})")
    return names, np.array([[r[1], r[2]] for r in rows], np.float64)


def check_inside(xy: np.ndarray, names: list[str], image_hw: tuple[int, int], path) -> None:
    """Every point must lie on the first frame: 0 <= x <= W - 1, 0 <= y <= H - 1."""
    h, w = image_hw
    for name, (x, y) in zip(names, xy):
        if not (0 <= x <= w - 1 and 0 <= y <= h - 1):
            raise InputError(f"{path}: point {name!r} at (x={x:g}, y={y:g}) is outside the {w}x{h} first frame")


def write_tracks(
    out_dir: str | os.PathLike, names: list[str], xy: np.ndarray, visible: np.ndarray, score: np.ndarray
) -> tuple[Path, Path]:
    """``points.csv`` and ``points.json`` for tracks ``xy T J 2``, ``visible T J``, ``score T J`` (atomic each)."""
    out_dir = Path(out_dir)
    csv_path, json_path = out_dir / "points.csv", out_dir / "points.json"
    with atomic_path(csv_path) as tmp, open(tmp, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["frame", "name", "x", "y", "visible", "score"])
        for t in range(len(xy)):
            for j, name in enumerate(names):
                x, y = xy[t, j]
                writer.writerow(
                    [
                        t,
                        name,
                        "" if np.isnan(x) else f"{x:.2f}",
                        "" if np.isnan(y) else f"{y:.2f}",
                        int(visible[t, j]),
                        f"{score[t, j]:.4f}",
                    ]
                )

    def rounded(values):
        return np.round(np.asarray(values, np.float64), 4).tolist()  # NaN stays NaN: null in the file

    data = {
        "names": list(names),
        "coordinates": "(x, y) pixels of the frames as read, 0-based",
        "frames": [
            {
                "frame": t,
                "x": rounded(xy[t, :, 0]),
                "y": rounded(xy[t, :, 1]),
                "visible": [bool(v) for v in visible[t]],
                "score": rounded(score[t]),
            }
            for t in range(len(xy))
        ],
    }
    return csv_path, write_strict_json(json_path, data)
