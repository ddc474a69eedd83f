# @package _global_
# The semi-cylinder experiment on a scene nobody tuned for: another panorama built from
# scikit-image's photographs (panorama_seed 1: other photos in another order, so the
# feature-poor stretches fall elsewhere), every other setting the cylinder's.
#   python -m framework run +experiment=cylinder_panorama1
#   python -m framework run +experiment=cylinder_panorama1 job=scene   # views.json, views.png
defaults:
  - cylinder
  - _self_
experiment: cylinder_panorama1
simulator:
  panorama_seed: 1
