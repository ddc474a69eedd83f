# @package _global_
# Servo to one reference view of the semi-cylinder (section IV-B scene) from a start displaced
# by 10% of the camera-to-wall distance and 10 degrees in random directions (seeded); the arm
# starts at the configuration nearest that pose.
#   python -m framework run +experiment=cylinder_local
#   python -m framework run -m +experiment=cylinder_local seed=0,1,2,3,4,5,6,7,8,9
defaults:
  - override /simulator: cylinder
experiment: cylinder_local
# All matches in the moments (up to about 800 here): a subsample that shifts whenever one match
# comes or goes makes the moments jump near the goal.
moments:
  max_points: 2000
task:
  goal: r2_c10
  start: ""
  perturb_translation: 0.1
  perturb_rotation_deg: 10.0
