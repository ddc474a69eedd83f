# The paper's network: 16 hidden neurons, back-propagation, early stopping on validation runs.
name: mlp
inputs: f+c          # f: the feature errors only; f+c: and the control criteria c(I)
hidden: 16
learning_rate: 0.01
max_epochs: 3000
patience: 200
weight_decay: 0.01     # L2 penalty (Adam) of both networks
target: iterations   # the time network's scale: iterations (the cost) or log1p
seed: 0
