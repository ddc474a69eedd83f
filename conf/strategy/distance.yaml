# Knows the views' poses: switches to the visible view nearest the goal pose (ignores features).
name: distance
every: 5
neighbourhood: 1
