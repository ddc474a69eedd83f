# The paper's online switching: every 5th cycle, the candidate with the least estimated cost +
# cost-to-go weighted by nodes to the goal; a better view must win twice in a row (hysteresis).
name: cost_optimal
every: 5
confirmations: 2
# relative: cost-to-go x candidate's nodes to the goal / current view's; hops: x candidate's
# nodes to the goal (literal; jumps to any visible view nearer the goal); none: unweighted
weighting: relative
neighbourhood: 1      # candidates: views within this many graph edges of the current (0: all)
# A view is a candidate once it shares this many features with the current image (the view
# graph's floor, as static's planned edges) and the estimator gives it navigation.min_success.
min_matches: ${graph.min_shared}
# A view short of the goal is left once its transition has converged by the rule the costs
# count to (reached: 10% of the training runs' mean initial error), or once settled there.
move_on: reached
# A switch must lower the cost-to-go (no limit cycle); false: the paper's hop weighting alone.
progress: true
