"""How far the flow teacher's matches move on real kinetics-mini clips (6 fps, 256x256, stride 8, 40 clips, seed 0).

python scripts/flow_teacher_stats.py   (from the repository root; about a minute)
"""

from pathlib import Path

import numpy as np
import torch

from vidcolor.data.clips import ClipDataset, clip_span_sec
from vidcolor.data.index import build_index

GRID = 32  # 256 / stride 8
CLIPS = 40


def main() -> None:
    torch.set_num_threads(1)
    index = build_index(Path("../shared/data/kinetics-mini/train"), clip_span_sec(4, 6.0))
    settings = {
        "no jitter": dict(target_shift=0, target_scale=0),
        "cpu_track jitter": dict(target_shift=0.25, target_scale=0.15),
    }
    for name, kw in settings.items():
        ds = ClipDataset(index.videos, CLIPS, size=256, seed=0, augment=True, flow_teacher="dis", **kw)
        kept, total, dist = 0, 0, []
        for k in range(CLIPS):
            match = ds[k]["match"].numpy()  # target cell -> reference cell, -1: no match
            ok = match >= 0
            total += match.size
            kept += int(ok.sum())
            cell = np.arange(match.size)
            dy = match[ok] // GRID - cell[ok] // GRID
            dx = match[ok] % GRID - cell[ok] % GRID
            dist.append(np.maximum(abs(dy), abs(dx)))  # cells moved (chessboard distance)
        d = np.concatenate(dist)
        print(
            f"{name}: matched {kept / total:.1%} of cells; of those, same cell {np.mean(d == 0):.1%}, "
            f"1 cell {np.mean(d == 1):.1%}, >=2 cells {np.mean(d >= 2):.1%}"
        )


if __name__ == "__main__":
    main()
