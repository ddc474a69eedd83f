# @package _global_
# The estimation study on the globe (section III-B, Tables I-II, Fig. 3): 150 training runs
# from random poses around the globe, each to a reference view sharing >= n_min features with
# its start; the f-only and f+c networks and the linear baselines, scored on held-out runs.
#   python -m framework run +experiment=sphere_cost
experiment: sphere_cost
job: cost_study
# The globe scene of the navigation experiment and its estimation study (shared, so the study's
# training data and network are the navigation's): a 30 x 30 degree grid of reference views;
# the 300 strongest SIFT features per image, so that views two grid steps apart rarely share
# the 15 features an edge needs (neighbours over land share 40 and more, over the South
# Pacific 10 to 15: the Pacific problem).
simulator:
  lat_step_deg: 30.0
  lon_step_deg: 30.0
extractor:
  n_features: 300
graph:
  min_shared: 15
# Training runs as a navigation meets its transitions: from near a reference view (up to 25% of
# the working distance and 5 degrees off) to one of the 15 views nearest the start that share
# n_min features with it (neighbours, and some two grid steps away that mostly fail).
training:
  runs: 200
  candidates: 15
  spread_translation: 0.25
  spread_rotation_deg: 5.0
  max_iterations: 80
recording:
  enabled: false
