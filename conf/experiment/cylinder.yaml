# @package _global_
# The paper's robot experiment (section IV-B): a camera on a 5-DOF arm crosses the inside of a
# semi-cylinder from the upper-left reference view to the lower-right one, switching among the
# views of a 15 x 6 grid (10 degrees, 5 cm apart) with the cost_optimal strategy
# (strategy=distance or static for the others).
#   python -m framework run +experiment=cylinder
#   python -m framework run -m +experiment=cylinder strategy=cost_optimal,distance,static
defaults:
  - override /simulator: cylinder
  - override /strategy: cost_optimal
experiment: cylinder
extractor:
  n_features: 300
# The 300 strongest SIFT features per image. Measured on the 15 x 6 grid: views one column
# apart share 30-160 features (10-30 across the thin stretch at columns 2-4, 1-2 in its top
# and bottom rows), one row apart 45-190, two columns apart 1-70; an edge needs 15, so the
# graph crosses the thin stretch only through its middle rows (2-4).
graph:
  min_shared: 15
# Training runs in this scene (starts near random reference views); 100 runs keep the
# training within about 15 minutes on two cores.
training:
  runs: 100
  max_iterations: 60
task:
  start: r0_c00
  goal: r5_c14
controller:
  max_iterations: 1500
