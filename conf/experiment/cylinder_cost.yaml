# @package _global_
# The estimation study (section III-B, Tables I-II, Fig. 3) in the semi-cylinder scene of the
# robot experiment (section IV-B): training runs of the 5-DOF arm from starts near random
# reference views, each to a view sharing >= n_min features with its start; the f-only and f+c
# networks and the linear baselines, scored on held-out runs.
#   python -m framework run +experiment=cylinder_cost
experiment: cylinder_cost
job: cost_study
defaults:
  - override /simulator: cylinder
# The scene settings of the navigation experiment (conf/experiment/cylinder.yaml), shared so
# the study's training data and network are the navigation's.
extractor:
  n_features: 300
moments:
  max_points: 300
training:
  runs: 100
  max_iterations: 60
recording:
  enabled: false
