# @package _global_
# The estimation study on the globe (section III-B, Tables I-II, Fig. 3): 150 training runs
# from random poses around the globe, each to a reference view sharing >= n_min features with
# its start; the f-only and f+c networks and the linear baselines, scored on held-out runs.
#   python -m framework run +experiment=sphere_cost
experiment: sphere_cost
job: cost_study
simulator:
  lat_step_deg: 30.0
  lon_step_deg: 30.0
recording:
  enabled: false
