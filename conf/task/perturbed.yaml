# Start at the goal view displaced by a random motion of the given size (drawn from `seed`).
goal: lat+30_lon+015
start: ""
perturb_translation: 0.1     # fraction of the working distance
perturb_rotation_deg: 10.0
