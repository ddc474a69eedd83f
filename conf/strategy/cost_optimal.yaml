# The paper's online switching: every 5th cycle, the candidate with the least estimated cost +
# hop-weighted cost-to-go; a better view must win twice in a row (hysteresis).
name: cost_optimal
every: 5
confirmations: 2
weighting: hops       # hops: cost-to-go weighted by the nodes to the goal; none: unweighted
neighbourhood: 1      # candidates: views within this many graph edges of the current (0: all)
