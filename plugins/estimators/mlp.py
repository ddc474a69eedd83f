"""``mlp``: the paper's network, a multilayer perceptron with 16 hidden neurons (section III-B).

Trained with back-propagation on standardised inputs — the normalised feature errors (eq. 4),
and with ``inputs=f+c`` the control criteria (eq. 5-9) too — to predict the iterations still
needed, normalised by the largest in the training data as the paper's costs (Table II), on the
converged training runs, with early stopping on the validation runs. Back-propagation steps
through small batches of samples in a new random order every epoch, with Adam's adaptive step:
closer to the paper's "standard back-propagation" (a step per sample) than one step on all
samples per epoch (``batch_size: 0``, the full-batch variant). The target is the cost
itself (``target: iterations``): what Pearson's r (eq. 10) and the planner's expected cost are
about; ``target: log1p`` fits ``log(1 + iterations)`` instead.

Measured on the globe's 800 task-space training runs (5-fold cross-validation by run, r of the
f+c network on the held-out runs, eq. 10): one full-batch Adam step per epoch with tanh units
and weight decay 0.01 (the full-batch variant) stopped at 0.877, hardly above least
squares (0.871), and its error on the training runs was that on the held-out runs (RMSE 0.108
and 0.106 of the largest cost): under-fitted, not short of data. Batches of 256 samples with
ReLU units: 0.890; with tanh units 0.881. A stand-alone script of the same training: ELU and
SiLU 0.888, sigmoid 0.883, weight decay 0 to 1e-4 0.889-0.891, and 2 x 128 ReLU units 0.890:
16 neurons lose little.

A second network of the same shape, trained with the cross-entropy loss on every training run,
predicts whether a transition converges at all; the planner's cost combines both
(:class:`framework.estimator.Estimate`).

Trained models are cached under ``runs/cache/models/`` as plain state dicts with the
normalisation constants and a format version, and loaded with ``torch.load(weights_only=True)``:
a model file never runs code. torch is imported when a network is trained or used, not when the
plugin is registered: runs that need no network (and every sweep worker) start faster.
"""

from __future__ import annotations

import math
import warnings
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

FORMAT = 6


@dataclass
class MLPConfig:
    inputs: str = "f+c"
    hidden: int = 16
    #: the hidden units' nonlinearity: relu, tanh or sigmoid
    activation: str = "relu"
    learning_rate: float = 0.003
    #: samples per back-propagation step; 0: every training sample at once
    batch_size: int = 256
    max_epochs: int = 1000
    #: epochs without improvement of the validation loss before training stops
    patience: int = 60
    #: L2 penalty of Adam on every weight and bias (both networks)
    weight_decay: float = 0.0001
    #: "iterations": the normalised cost; "log1p": log(1 + iterations), normalised
    target: str = "iterations"
    seed: int = 0

    def check(self) -> None:
        """Every setting a user may get wrong, before any data is collected (the registry
        calls this when the config group is read, and :func:`create` before training)."""
        check_inputs(self.inputs)
        check_target(self.target)
        if self.activation not in ACTIVATIONS:
            raise ConfigError(
                f"estimator.activation: '{self.activation}'; allowed: {', '.join(ACTIVATIONS)}"
            )
        for name in ("hidden", "max_epochs", "patience"):
            if getattr(self, name) < 1:
                raise ConfigError(f"estimator.{name}: {getattr(self, name)}; allowed: 1 or more")
        if self.batch_size < 0:
            raise ConfigError(
                f"estimator.batch_size: {self.batch_size}; allowed: 0 (every sample) or more"
            )
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ConfigError(
                f"estimator.learning_rate: {self.learning_rate}; allowed: a finite number > 0"
            )
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise ConfigError(
                f"estimator.weight_decay: {self.weight_decay}; allowed: a finite number >= 0"
            )


#: the scale the time network learns the iterations on: (forward, inverse)
TARGETS = {
    "iterations": (lambda y: np.asarray(y, dtype=float), lambda z: z),
    "log1p": (np.log1p, np.expm1),
}


#: the hidden units' nonlinearity: name -> torch.nn class name
ACTIVATIONS = {"relu": "ReLU", "tanh": "Tanh", "sigmoid": "Sigmoid"}


def check_target(target: str) -> str:
    if target not in TARGETS:
        raise ConfigError(f"estimator.target: '{target}'; allowed: {', '.join(TARGETS)}")
    return target


def network(n_inputs: int, hidden: int, activation: str) -> nn.Module:
    from torch import nn

    unit = getattr(nn, ACTIVATIONS[activation])
    return nn.Sequential(nn.Linear(n_inputs, hidden), unit(), nn.Linear(hidden, 1))


def train(
    cfg: MLPConfig,
    x: torch.Tensor,
    y: torch.Tensor,
    xv: torch.Tensor,
    yv: torch.Tensor,
    loss_fn: nn.Module,
) -> nn.Module:
    """Back-propagation (Adam) on batches of ``cfg.batch_size`` samples in a new random order
    every epoch, with early stopping on the validation loss; reproducible by ``cfg.seed``."""
    import torch

    torch.manual_seed(cfg.seed)
    order = torch.Generator().manual_seed(cfg.seed)
    net = network(x.shape[1], cfg.hidden, cfg.activation)
    optimiser = torch.optim.Adam(
        net.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay
    )
    batch = cfg.batch_size if cfg.batch_size > 0 else len(x)
    best, best_state, waited = np.inf, None, 0
    for _ in range(cfg.max_epochs):
        net.train()
        for idx in torch.randperm(len(x), generator=order).split(batch):
            optimiser.zero_grad()
            loss = loss_fn(net(x[idx]), y[idx])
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
    if best_state is None:
        raise UserError(
            "estimator training diverged (the validation loss was never finite); "
            f"lower estimator.learning_rate ({cfg.learning_rate:g})"
        )
    net.load_state_dict(best_state)
    return net.eval()


class MLPEstimator(Estimator):
    """The trained networks and the constants that turn f(I), c(I) into their inputs."""

    def __init__(
        self,
        inputs,
        net,
        success_net,
        x_mean,
        x_std,
        y_scale,
        ranges,
        hidden,
        budget,
        target,
        activation,
    ):
        self.inputs, self.hidden, self.budget = inputs, hidden, float(budget)
        self.activation = activation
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
            cfg.activation,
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
                "activation": self.activation,
            },
            path,
        )

    @classmethod
    def load(cls, path: Path) -> MLPEstimator:
        import torch

        try:
            with warnings.catch_warnings():  # a foreign pickle's protocol: the error says it
                warnings.simplefilter("ignore", UserWarning)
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
        activation = state["activation"]
        net = network(len(x_mean), hidden, activation)
        success_net = network(len(x_mean), hidden, activation)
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
            activation,
        )


def create(cfg: MLPConfig, training, cache: Cache | None = None, **_: object) -> MLPEstimator:
    """The paper's network: one hidden layer of 16 neurons, trained by back-propagation."""
    cfg.check()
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
