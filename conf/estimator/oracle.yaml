# The true cost, by simulating each transition with the run's own rig (exact, slow).
name: oracle
max_iterations: 0    # iteration budget of a simulated transition (0: the training runs')
