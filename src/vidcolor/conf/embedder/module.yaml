# Your own network: any Hydra _target_ returning a torch module that maps frames N C H W to a feature map N D h w
# (or an object with the embedder interface: backbone + head, or embed_frames). Embedded frame by frame (2D).
#   vidcolor eval embedder=module embedder.net._target_=transformers.ResNetModel.from_pretrained \
#     +embedder.net.pretrained_model_name_or_path=/models/resnet-18 \
#     'embedder.layers=[embedder,encoder.stages.0,encoder.stages.1]'          (docs/USAGE.md: "Embedders")
defaults:
  - /aliases/embedder
kind: module
net:
  _target_: ???      # e.g. torchvision.models.resnet18 (its arguments: +embedder.net.KEY=VALUE)
weights: null        # a local state_dict file (torch.save, read as data only; or .safetensors) loaded strictly
layers: null         # run only these submodules in order: a classifier cut to a feature map (dotted names)
output: null         # the net returns a tuple / dict / ModelOutput: the index or key of the feature map
input: rgb           # gray | rgb (what each means: src/vidcolor/inference.py, the input contract)
mean: [0.485, 0.456, 0.406]   # ImageNet's, as ImageNet backbones expect
std: [0.229, 0.224, 0.225]
stride: 8            # its output stride: checked on the first frames (h = ceil(H / stride))
