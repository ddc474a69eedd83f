# Random tasks: pair number `pair` of `pairs` (start, goal) pairs of distinct reference views,
# drawn from `pair_seed` (pair i is the same for any pairs > i). task.start / task.goal (also
# an experiment's) are ignored. Sweep over the pairs and compare the strategies:
#   python -m framework run -m +experiment=sphere task=random_pairs 'task.pair=range(20)' \
#     strategy=cost_optimal,distance,static hydra/launcher=joblib
goal: ""
start: ""
pairs: 20
pair: 0
pair_seed: 0
perturb_translation: 0.1
perturb_rotation_deg: 10.0
