# The true cost: each transition is run in the simulator and its iterations counted.
name: oracle
failure_cost: 200.0  # as training.failure_cost
