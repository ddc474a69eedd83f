# @package _global_
# The paper's robot experiment (section IV-B): a camera on a 5-DOF arm crosses the inside of a
# semi-cylinder from the upper-left reference view to the lower-right one, switching among the
# views of a 15 x 6 grid (10 degrees, 5 cm apart) with the cost_optimal strategy
# (strategy=distance or static for the others).
#   python -m framework run +experiment=cylinder
#   python -m framework run -m +experiment=cylinder strategy=cost_optimal,distance,static
#   python -m framework run +experiment=cylinder job=edge_study  # one transition, 60 edges
# The controller is the default, epipolar (controller=moments: the paper's law).
defaults:
  - override /simulator: cylinder
  - override /strategy: cost_optimal
experiment: cylinder
extractor:
  n_features: 300
# The 300 strongest SIFT features per image. Measured on the 15 x 6 grid: views one column
# apart share 20-155 features, except across the thin stretch (columns 2-4: 20-40 in rows 1-3,
# 1-20 in rows 0, 4, 5) and between columns 7 and 8 (the launch photo's night sky: 1-4 in
# rows 0-3, 26-36 in rows 4-5); one row apart 60-210 (8-10 in the sky-only top views); two
# columns apart 0-40. The view graph is the default's, as for every scene: the paper's five
# shared features, costed by the estimator (conf/config.yaml, graph and navigation).
# Training runs in this scene (starts near random reference views): 100 runs take about 40 s
# on two cores.
training:
  runs: 100
  max_iterations: 60
task:
  start: r0_c00
  goal: r5_c14
stop:
  max_iterations: 1500
# No subsampling of the matched set (at most 300 matches): a subset that shifts whenever one
# match comes or goes makes the moments jump near the goal.
moments:
  max_points: 300
