# @package _global_
# The paper's main experiment (section IV-A): from above the north pole to the south pole
# reference view of the globe, switching among reference views on a 30 x 30 degree grid.
#   python -m framework run +experiment=sphere                       # cost-optimal (default)
#   python -m framework run -m +experiment=sphere strategy=cost_optimal,distance,static
defaults:
  - override /strategy: cost_optimal
experiment: sphere
simulator:
  lat_step_deg: 30.0
  lon_step_deg: 30.0
task:
  start: north_pole
  goal: south_pole
controller:
  max_iterations: 1500
