# The root config. Every key is validated against framework/schema.py before anything runs;
# each plugin group (simulator, extractor, strategy) against the schema its plugin registered.
defaults:
  - simulator: globe
  - extractor: sift
  - strategy: fixed
  - controller: full
  - task: perturbed
  - _self_

seed: 0
experiment: ""
# Teach-in views, textures, datasets, models; keyed by every setting that changes them.
cache_dir: runs/cache
# Extra plugin modules to import (a plugin of your own without packaging it).
plugins: []
# Worker processes for teach-in and training runs (0: one per core).
workers: 0

matcher:
  ratio: 0.8
  ransac_px: 1.0
  ransac_min: 15

recording:
  enabled: true
  jpeg_quality: 80
  image_every: 1

hydra:
  job:
    name: run
    chdir: false
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
