# Where things are. Every path can be overridden on the command line (paths.data_dir=/data) or by environment.
root_dir: ${oc.env:VIDCOLOR_ROOT,${repo_root:}}
# the shared real-data folder (DAVIS / JHMDB / BADJA / Kinetics-style samples), beside the repository by default
data_dir: ${oc.env:VIDCOLOR_DATA,${paths.root_dir}/../shared/data}
# the small real sample bundled in the repository (used by `make demo` when nothing else is given)
sample_dir: ${paths.root_dir}/assets/sample
output_dir: ${hydra:runtime.output_dir}
# the model shipped with the repository (assets/models/cpu_track/card.md): the default ckpt of eval, track,
# colorize and embed-pca
default_model: ${shipped_model:}    # vidcolor.resources: $VIDCOLOR_MODEL, the package data, else assets/models/
