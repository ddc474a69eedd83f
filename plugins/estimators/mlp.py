"""``mlp``: the paper's network, a multilayer perceptron with 16 hidden neurons (section III-B).

Trained with back-propagation (Adam, full batch) on standardised inputs — the normalised feature
errors, and with ``inputs=f+c`` the control criteria too — to predict the iterations still
needed, with early stopping on the validation runs. Trained models are cached under
``runs/cache/models/`` as a plain state dict with the normalisation constants and a format
version, and loaded with ``torch.load(weights_only=True)``: a model file never runs code.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from framework import hookimpl
from framework.cache import Cache, digest
from framework.dataset import TrainingData
from framework.errors import UserError
from framework.estimator import Estimator, check_inputs, design_matrix

FORMAT = 1


@dataclass
class MLPConfig:
    inputs: str = "f+c"
    hidden: int = 16
    learning_rate: float = 0.01
    max_epochs: int = 3000
    #: epochs without improvement of the validation loss before training stops
    patience: int = 200
    weight_decay: float = 0.0
    seed: int = 0


def network(n_inputs: int, hidden: int) -> nn.Module:
    return nn.Sequential(nn.Linear(n_inputs, hidden), nn.Tanh(), nn.Linear(hidden, 1))


class MLPEstimator(Estimator):
    """A trained network and the constants that turn f(I), c(I) into its inputs."""

    def __init__(self, inputs, net, x_mean, x_std, y_scale, ranges, hidden):
        self.inputs, self.net, self.hidden = inputs, net.eval(), hidden
        self.x_mean, self.x_std = np.asarray(x_mean), np.asarray(x_std)
        self.y_scale, self.ranges = float(y_scale), np.asarray(ranges)

    @classmethod
    def fit(cls, cfg: MLPConfig, data: TrainingData) -> MLPEstimator:
        torch.manual_seed(cfg.seed)
        ranges = data.ranges
        X = design_matrix(data.train.f, data.train.c, ranges, cfg.inputs)
        Xv = design_matrix(data.validation.f, data.validation.c, ranges, cfg.inputs)
        x_mean, x_std = X.mean(axis=0), np.maximum(X.std(axis=0), 1e-9)
        y_scale = max(float(data.train.label.max()), 1.0)

        def tensors(A, y):
            a = torch.tensor((A - x_mean) / x_std, dtype=torch.float32)
            return a, torch.tensor(y / y_scale, dtype=torch.float32)[:, None]

        xt, yt = tensors(X, data.train.label)
        xv, yv = tensors(Xv, data.validation.label)
        net = network(X.shape[1], cfg.hidden)
        optimiser = torch.optim.Adam(
            net.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay
        )
        loss_fn = nn.MSELoss()
        best, best_state, waited = np.inf, None, 0
        for _ in range(cfg.max_epochs):
            net.train()
            optimiser.zero_grad()
            loss = loss_fn(net(xt), yt)
            loss.backward()
            optimiser.step()
            net.eval()
            with torch.no_grad():
                val = float(loss_fn(net(xv), yv))
            if val < best - 1e-7:
                best, waited = val, 0
                best_state = {k: v.clone() for k, v in net.state_dict().items()}
            else:
                waited += 1
                if waited >= cfg.patience:
                    break
        net.load_state_dict(best_state)
        return cls(cfg.inputs, net, x_mean, x_std, y_scale, ranges, cfg.hidden)

    def predict(self, f, c, starts=None) -> np.ndarray:
        X = design_matrix(f, c, self.ranges, self.inputs)
        x = torch.tensor((X - self.x_mean) / self.x_std, dtype=torch.float32)
        with torch.no_grad():
            y = self.net(x)[:, 0].numpy().astype(float)
        return np.maximum(y * self.y_scale, 0.0)

    def save(self, path: Path) -> None:
        torch.save(
            {
                "format": FORMAT,
                "inputs": self.inputs,
                "hidden": self.hidden,
                "state_dict": self.net.state_dict(),
                "x_mean": torch.tensor(self.x_mean),
                "x_std": torch.tensor(self.x_std),
                "y_scale": self.y_scale,
                "ranges": torch.tensor(self.ranges),
            },
            path,
        )

    @classmethod
    def load(cls, path: Path) -> MLPEstimator:
        try:
            state = torch.load(path, weights_only=True)
        except Exception as exc:
            raise UserError(f"model file {path} cannot be read safely ({exc})") from None
        if not isinstance(state, dict) or state.get("format") != FORMAT:
            found = state.get("format") if isinstance(state, dict) else "none"
            raise UserError(
                f"model file {path} has format {found}, this version reads format {FORMAT}; "
                "delete the file to retrain it"
            )
        x_mean = state["x_mean"].numpy()
        net = network(len(x_mean), int(state["hidden"]))
        net.load_state_dict(state["state_dict"])
        return cls(
            state["inputs"],
            net,
            x_mean,
            state["x_std"].numpy(),
            state["y_scale"],
            state["ranges"].numpy(),
            int(state["hidden"]),
        )


def create(cfg: MLPConfig, training, cache: Cache | None = None, **_: object) -> MLPEstimator:
    """The paper's network: one hidden layer of 16 neurons, trained by back-propagation."""
    check_inputs(cfg.inputs)
    data: TrainingData = training()
    if cache is None:
        return MLPEstimator.fit(cfg, data)
    key = digest(FORMAT, data.key, asdict(cfg))
    return cache.get_or_build(
        "models", key, ".pt", lambda tmp: MLPEstimator.fit(cfg, data).save(tmp), MLPEstimator.load
    )


@hookimpl
def register_estimators(register):
    register("mlp", create, config=MLPConfig)
