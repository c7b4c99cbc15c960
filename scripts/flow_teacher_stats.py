"""How far the flow teacher's matches move on real kinetics-mini clips (6 fps, 256x256, stride 8, 40 clips, seed 0).

    python scripts/flow_teacher_stats.py   (from the repository root; about a minute)
"""
import numpy as np, torch
from pathlib import Path
from vidcolor.data.clips import ClipDataset, build_index, clip_span_sec
torch.set_num_threads(1)
index = build_index(Path("../shared/data/kinetics-mini/train"), clip_span_sec(4, 6.0))
for name, kw in {"no jitter": dict(target_shift=0, target_scale=0), "cpu_track jitter": dict(target_shift=0.25, target_scale=0.15)}.items():
    ds = ClipDataset(index.videos, 40, size=256, seed=0, augment=True, flow_teacher="dis", **kw)
    moved, kept, total, dist = 0, 0, 0, []
    for k in range(40):
        m = ds[k]["match"].numpy(); g = 32
        ok = m >= 0; total += m.size; kept += ok.sum()
        idx = np.arange(m.size)
        dy = m[ok] // g - idx[ok] // g; dx = m[ok] % g - idx[ok] % g
        d = np.maximum(abs(dy), abs(dx)); dist.append(d); moved += (d > 0).sum()
    d = np.concatenate(dist)
    print(f"{name}: matched {kept/total:.1%} of cells; of those, same cell {np.mean(d==0):.1%}, 1 cell {np.mean(d==1):.1%}, >=2 cells {np.mean(d>=2):.1%}")
