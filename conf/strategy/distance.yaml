# Knows the views' poses: switches to the visible view nearest the goal pose (ignores features).
name: distance
every: 5
neighbourhood: 1
# A view is a candidate once it shares this many features with the current image: by default
# the view graph's edge threshold (what the framework deems enough to servo on).
min_matches: ${graph.min_shared}
# Distance to the goal: "path", the task-space length of the shortest route through the view
# graph (the poses of the views are known); "straight", the straight line to the goal pose.
metric: path
