# Least squares on the same inputs as the network.
name: linear
inputs: f+c
l2: 0.001            # L2 penalty of the success model (logistic regression)
