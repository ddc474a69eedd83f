# @package _global_
# The paper's main experiment (section IV-A): from above the north pole to the south pole
# reference view of the globe, switching among reference views on a 30 x 30 degree grid.
#   python -m framework run +experiment=sphere                       # cost-optimal (default)
#   python -m framework run -m +experiment=sphere strategy=cost_optimal,distance,static
#   python -m framework run +experiment=sphere job=edge_study    # one transition, 60 edges
# The controller is the default, epipolar (controller=moments: the paper's law; README,
# Controllers).
defaults:
  - override /strategy: cost_optimal
experiment: sphere
# The globe scene (the estimation study, conf/experiment/sphere_cost.yaml, uses the same): a
# 30 x 30 degree grid of reference views; the 300 strongest SIFT features per image
# (neighbours over land share 40 and more, over the South Pacific 10 to 15: the Pacific
# problem). The view graph is the default's, as for every scene: the paper's five shared
# features, costed by the estimator (conf/config.yaml, graph and navigation).
simulator:
  lat_step_deg: 30.0
  lon_step_deg: 30.0
extractor:
  n_features: 300
# Training runs as a navigation meets its transitions: from near a reference view (up to 25% of
# the working distance and 5 degrees off) to one of the 15 views nearest the start that share
# n_min features with it (neighbours, and some two grid steps away that mostly fail). The study
# trains on starts all around the globe instead, which predicts better on held-out runs, but
# with the network trained that way this route diverged near the south pole.
training:
  runs: 200
  candidates: 15
  spread_translation: 0.25
  spread_rotation_deg: 5.0
  max_iterations: 80
task:
  start: north_pole
  goal: south_pole
stop:
  max_iterations: 1500
