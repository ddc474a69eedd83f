# The true cost, by simulating each transition with the run's own rig (exact, slow).
name: oracle
inputs: f+c          # for sweeps that set it for every estimator; the oracle ignores it
max_iterations: 0    # iteration budget of a simulated transition (0: the training runs')
