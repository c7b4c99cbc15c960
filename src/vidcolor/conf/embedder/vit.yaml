# A transformers ViT from a local folder (ViTModel for DINO-style checkpoints, Dinov2Model, Dinov2 with registers:
# whatever AutoModel builds from its config.json; nothing is downloaded): the patch tokens of one layer as a
# feature map at the patch stride, CLS and register tokens dropped, position embeddings interpolated to the frame.
#   vidcolor eval embedder=vit embedder.path=DIR propagator=dino          (DIR: save_pretrained of the model)
#   python scripts/random_vit.py --arch vit-s8 OUT   (a ViT-S/8-shaped config, for embedder.random_init=true)
defaults:
  - /aliases/embedder
kind: vit
path: ???            # a local folder: config.json + weights (model.safetensors / pytorch_model.bin)
random_init: false   # true: only config.json is read, the weights are drawn with `seed` (the no-learning floor)
seed: ${random_seed}
layer: -1            # which block's tokens: -1 the last (negative: from the end), 1..L after block k
norm: true           # apply the model's final LayerNorm to them (= last_hidden_state; DINO's get_intermediate_layers)
mean: [0.485, 0.456, 0.406]   # ImageNet's, RGB (DINO's own script divides red by 0.228)
std: [0.229, 0.224, 0.225]
