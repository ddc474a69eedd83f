# The paper's network: 16 hidden neurons, back-propagation, early stopping on validation runs.
name: mlp
inputs: f+c          # f: the feature errors only; f+c: and the control criteria c(I)
hidden: 16
activation: relu     # relu, tanh or sigmoid
learning_rate: 0.003
batch_size: 256      # samples per back-propagation step (0: every sample at once)
max_epochs: 1000
patience: 60         # epochs without a better validation loss before training stops
weight_decay: 0.0001 # L2 penalty (Adam) of both networks
target: iterations   # the time network's scale: iterations (the cost) or log1p
seed: 0
