# @package _global_
# The estimation study on the globe (section III-B, Tables I-II, Fig. 3): training runs from
# random poses spread over the whole task space (the paper's procedure), each to a reference
# view sharing >= n_min features with its start; the f-only and f+c networks and the linear
# baselines, scored on held-out runs. The first run collects 800 runs (about 10 min on two
# cores); a second one reads everything from runs/cache/.
#   python -m framework run +experiment=sphere_cost
#   python -m framework run +experiment=sphere_cost study.ceiling.probes=3   # + the noise ceiling
experiment: sphere_cost
job: cost_study
# The paper's law: the study reproduces section III-B, whose costs are the moments law's
# (`controller=epipolar` studies the default controller's own 800 runs).
defaults:
  - override /controller: moments
# The globe scene of the navigation experiment (conf/experiment/sphere.yaml): a 30 x 30 degree
# grid of reference views; the 300 strongest SIFT features per image (neighbours over land
# share 40 and more, over the South Pacific 10 to 15: the Pacific problem).
simulator:
  lat_step_deg: 30.0
  lon_step_deg: 30.0
extractor:
  n_features: 300
# Training runs from anywhere around the globe (Simulator.random_pose: any direction, the
# reference distance +-10%, rolled up to 20 and tilted up to 4 degrees) to one of the 15 views
# nearest the start that share n_min features with it (Table II: docs/results.md). The
# navigation trains on starts near the reference views instead (`training.starts=views`).
training:
  runs: 800
  starts: scene
  candidates: 15
  max_iterations: 80
recording:
  enabled: false
