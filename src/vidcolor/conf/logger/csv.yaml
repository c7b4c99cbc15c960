csv:
  _target_: vidcolor.lit.logger.ResumableCSVLogger   # Lightning's CSVLogger, but a resume into the run dir keeps the rows
  save_dir: ${paths.output_dir}
  name: csv
  version: ""
