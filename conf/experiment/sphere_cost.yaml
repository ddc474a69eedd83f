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
# The paper's law: the study reproduces section III-B, whose costs are the moments law's. With
# the default controller instead (`controller=epipolar`, its own 800 runs: 8 min) the f+c
# network reaches r_test 0.89 and r_cv 0.86 (f network 0.79 / 0.78, linear f+c 0.88 / 0.85,
# linear f 0.77 / 0.71): c(I) adds more there (0.11), the time of a transition is harder to
# tell from f(I) alone.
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
# nearest the start that share n_min features with it. 800 runs: the f+c network's r_test
# 0.91, cross-validated r_cv 0.89; 1600 runs are no better (0.89, 0.89). With the full-batch
# tanh network, these starts gave r_cv 0.85 at 200 runs and 0.88 at 800 where starts near the
# reference views (the navigation's training, `training.starts=views`) gave 0.79 and 0.85.
training:
  runs: 800
  starts: scene
  candidates: 15
  max_iterations: 80
recording:
  enabled: false
