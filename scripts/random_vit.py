"""Write the config.json of a randomly initialised ViT for `embedder=vit embedder.random_init=true` (the no-learning
floor of a features table): only the architecture is written, the weights are drawn from `embedder.seed`.

    python scripts/random_vit.py --arch vit-s8 OUT_DIR        (DINO ViT-S/8: transformers ViTModel, patch 8)
    python scripts/random_vit.py --arch dinov2-s14 OUT_DIR    (DINOv2 ViT-S/14: Dinov2Model, patch 14)
    python scripts/random_vit.py --arch vit-s8 --weights OUT_DIR   (also the weights, seed 0: a full local folder)
"""

from __future__ import annotations

import argparse

# ViT-S: 384 dims, 12 blocks of 6 heads, MLP 4x (DINO's vit_small / DINOv2's vits14)
VIT_S = dict(hidden_size=384, num_hidden_layers=12, num_attention_heads=6)
DINO_VIT_S = dict(VIT_S, intermediate_size=1536, image_size=224, qkv_bias=True, layer_norm_eps=1e-6)
ARCHS = {
    "vit-s8": ("ViTConfig", dict(DINO_VIT_S, patch_size=8)),
    "vit-s16": ("ViTConfig", dict(DINO_VIT_S, patch_size=16)),
    "dinov2-s14": ("Dinov2Config", dict(VIT_S, mlp_ratio=4, patch_size=14, image_size=518, layerscale_value=1.0)),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", choices=sorted(ARCHS), required=True)
    ap.add_argument("--weights", action="store_true", help="also save random weights (seed 0)")
    ap.add_argument("out")
    args = ap.parse_args()

    import torch
    import transformers

    name, values = ARCHS[args.arch]
    config = getattr(transformers, name)(**values)
    if args.weights:
        torch.manual_seed(0)
        extra = {"add_pooling_layer": False} if config.model_type == "vit" else {}
        transformers.AutoModel.from_config(config, **extra).save_pretrained(args.out)
    else:
        config.save_pretrained(args.out)
    print(f"wrote {args.out} ({args.arch}{', random weights' if args.weights else ', config only'})")


if __name__ == "__main__":
    main()
