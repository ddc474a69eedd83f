# Knows the views' poses: switches to the visible view nearest the goal (by its route through
# the view graph, metric below), ignoring the features' quality.
name: distance
every: 5
neighbourhood: 1
# A view is a candidate once it shares this many features with the current image (and the
# estimator gives it navigation.min_success). Fifteen, not the graph's floor of five: the
# strategy weighs no cost, so any view five matches reach is "nearest the goal"; with five,
# pole to pole on the globe jumped to such views until its recoveries were spent.
# Settled at a view short of the goal, the graph's floor (n_min) is enough.
min_matches: 15
# Distance to the goal: "path", the task-space length of the shortest route through the view
# graph (the poses of the views are known); "straight", the straight line to the goal pose.
metric: path
