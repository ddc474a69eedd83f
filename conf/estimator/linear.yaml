# Least squares on the same inputs as the network.
name: linear
inputs: f+c
