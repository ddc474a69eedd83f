"""``mlp``: the paper's network, a multilayer perceptron with 16 hidden neurons (section III-B).

Trained with back-propagation (Adam, full batch, weight decay) on standardised inputs — the
normalised feature errors (eq. 4), and with ``inputs=f+c`` the control criteria (eq. 5-9)
too — to predict the iterations still needed, normalised by the largest in the training data
as the paper's costs (Table II), on the converged training runs, with early stopping on the
validation runs. The target is the cost itself (``target: iterations``): what Pearson's r
(eq. 10) and the planner's expected cost are about; ``target: log1p`` fits
``log(1 + iterations)`` instead. Weight decay keeps the network from learning the few dozen
training runs by heart: on the globe (two datasets of 200 runs, 12 splits by run x 2 network
seeds), r of the f+c network on held-out runs is 0.78 with the log target and no decay, 0.83
on the plain scale, 0.84 with weight decay 0.01 (the linear baseline: 0.84). A second
network of the same shape, trained with the cross-entropy loss on every training run,
predicts whether a transition converges at all; the planner's cost combines both
(:class:`framework.estimator.Estimate`).

Trained models are cached under ``runs/cache/models/`` as plain state dicts with the
normalisation constants and a format version, and loaded with ``torch.load(weights_only=True)``:
a model file never runs code. torch is imported when a network is trained or used, not when the
plugin is registered: runs that need no network (and every sweep worker) start faster.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from framework import hookimpl
from framework.cache import Cache, digest
from framework.dataset import TrainingData
from framework.errors import ConfigError, UserError
from framework.estimator import Estimate, Estimator, check_inputs, design_matrix

if TYPE_CHECKING:
    import torch
    from torch import nn

FORMAT = 5


@dataclass
class MLPConfig:
    inputs: str = "f+c"
    hidden: int = 16
    learning_rate: float = 0.01
    max_epochs: int = 3000
    #: epochs without improvement of the validation loss before training stops
    patience: int = 200
    #: L2 penalty of Adam on every weight and bias (both networks)
    weight_decay: float = 0.01
    #: "iterations": the normalised cost; "log1p": log(1 + iterations), normalised
    target: str = "iterations"
    seed: int = 0


#: the scale the time network learns the iterations on: (forward, inverse)
TARGETS = {
    "iterations": (lambda y: np.asarray(y, dtype=float), lambda z: z),
    "log1p": (np.log1p, np.expm1),
}


def check_target(target: str) -> str:
    if target not in TARGETS:
        raise ConfigError(f"estimator.target: '{target}'; allowed: {', '.join(TARGETS)}")
    return target


def network(n_inputs: int, hidden: int) -> nn.Module:
    from torch import nn

    return nn.Sequential(nn.Linear(n_inputs, hidden), nn.Tanh(), nn.Linear(hidden, 1))


def train(
    cfg: MLPConfig,
    x: torch.Tensor,
    y: torch.Tensor,
    xv: torch.Tensor,
    yv: torch.Tensor,
    loss_fn: nn.Module,
) -> nn.Module:
    """Back-propagation (Adam, full batch) with early stopping on the validation loss."""
    import torch

    torch.manual_seed(cfg.seed)
    net = network(x.shape[1], cfg.hidden)
    optimiser = torch.optim.Adam(
        net.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay
    )
    best, best_state, waited = np.inf, None, 0
    for _ in range(cfg.max_epochs):
        net.train()
        optimiser.zero_grad()
        loss = loss_fn(net(x), y)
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
    return net.eval()


class MLPEstimator(Estimator):
    """The trained networks and the constants that turn f(I), c(I) into their inputs."""

    def __init__(
        self, inputs, net, success_net, x_mean, x_std, y_scale, ranges, hidden, budget, target
    ):
        self.inputs, self.hidden, self.budget = inputs, hidden, float(budget)
        self.target = check_target(target)
        self.net, self.success_net = net.eval(), success_net.eval()
        self.x_mean, self.x_std = np.asarray(x_mean), np.asarray(x_std)
        self.y_scale, self.ranges = float(y_scale), np.asarray(ranges)

    @classmethod
    def fit(cls, cfg: MLPConfig, data: TrainingData) -> MLPEstimator:
        import torch
        from torch import nn

        ranges = data.ranges
        X = design_matrix(data.train.f, data.train.c, ranges, cfg.inputs)
        x_mean, x_std = X.mean(axis=0), np.maximum(X.std(axis=0), 1e-9)

        def inputs(ds):
            A = design_matrix(ds.f, ds.c, ranges, cfg.inputs)
            return torch.tensor((A - x_mean) / x_std, dtype=torch.float32)

        def column(y):
            return torch.tensor(np.asarray(y, dtype=float), dtype=torch.float32)[:, None]

        done, done_val = data.train.converged(), data.validation.converged()
        forward = TARGETS[check_target(cfg.target)][0]
        y_scale = max(float(forward(done.label).max()), 1.0)
        net = train(
            cfg,
            inputs(done),
            column(forward(done.label) / y_scale),
            inputs(done_val),
            column(forward(done_val.label) / y_scale),
            nn.MSELoss(),
        )
        success_net = train(
            cfg,
            inputs(data.train),
            column(~data.train.censored),
            inputs(data.validation),
            column(~data.validation.censored),
            nn.BCEWithLogitsLoss(),
        )
        return cls(
            cfg.inputs,
            net,
            success_net,
            x_mean,
            x_std,
            y_scale,
            ranges,
            cfg.hidden,
            data.budget,
            cfg.target,
        )

    def estimate(self, f, c, starts=None) -> Estimate:
        import torch

        X = design_matrix(f, c, self.ranges, self.inputs)
        x = torch.tensor((X - self.x_mean) / self.x_std, dtype=torch.float32)
        with torch.no_grad():
            scaled = self.net(x)[:, 0].numpy().astype(float) * self.y_scale
            time = TARGETS[self.target][1](scaled)
            success = torch.sigmoid(self.success_net(x)[:, 0]).numpy().astype(float)
        return Estimate(np.maximum(time, 0.0), success, self.budget)

    def save(self, path: Path) -> None:
        import torch

        torch.save(
            {
                "format": FORMAT,
                "inputs": self.inputs,
                "hidden": self.hidden,
                "state_dict": self.net.state_dict(),
                "success_state_dict": self.success_net.state_dict(),
                "x_mean": torch.tensor(self.x_mean),
                "x_std": torch.tensor(self.x_std),
                "y_scale": self.y_scale,
                "ranges": torch.tensor(self.ranges),
                "budget": self.budget,
                "target": self.target,
            },
            path,
        )

    @classmethod
    def load(cls, path: Path) -> MLPEstimator:
        import torch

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
        hidden = int(state["hidden"])
        net, success_net = network(len(x_mean), hidden), network(len(x_mean), hidden)
        net.load_state_dict(state["state_dict"])
        success_net.load_state_dict(state["success_state_dict"])
        return cls(
            state["inputs"],
            net,
            success_net,
            x_mean,
            state["x_std"].numpy(),
            state["y_scale"],
            state["ranges"].numpy(),
            hidden,
            state["budget"],
            state["target"],
        )


def create(cfg: MLPConfig, training, cache: Cache | None = None, **_: object) -> MLPEstimator:
    """The paper's network: one hidden layer of 16 neurons, trained by back-propagation."""
    check_inputs(cfg.inputs)
    check_target(cfg.target)
    data: TrainingData = training()
    if cache is None:
        return MLPEstimator.fit(cfg, data)
    key = digest(FORMAT, data.models_key, asdict(cfg))
    return cache.get_or_build(
        "models", key, ".pt", lambda tmp: MLPEstimator.fit(cfg, data).save(tmp), MLPEstimator.load
    )


@hookimpl
def register_estimators(register):
    register("mlp", create, config=MLPConfig)
