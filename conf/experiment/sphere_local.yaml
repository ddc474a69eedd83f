# @package _global_
# Foundation experiment: one reference view of the globe (over Africa and Europe), the camera
# starting 10% of the camera-to-surface distance and 10 degrees away, in random directions.
#   python -m framework run +experiment=sphere_local
#   python -m framework run -m +experiment=sphere_local seed=0,1,2,3,4,5,6,7,8,9
experiment: sphere_local
task:
  goal: lat+30_lon+015
  start: ""
  perturb_translation: 0.1
  perturb_rotation_deg: 10.0
