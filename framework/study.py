"""The estimation study (paper, section III-B, Tables I-II, Fig. 3).

Collects (or reuses) the training runs, trains the configured models on the training runs,
and evaluates them on held-out runs: Pearson correlation of each criterion with the cost
(Table I, eq. 10), RMSE and correlation of each model (Table II), and estimate against true cost
with regression lines (Fig. 3). Costs are reported in iterations and, as in the paper,
normalised by the largest cost in the training data.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import mannwhitneyu, pearsonr

from framework.cache import Cache, atomic_write, atomic_write_json
from framework.criteria import NAMES as CRITERIA
from framework.criteria import normalised_error, total_error
from framework.dataset import Dataset, TrainingData
from framework.errors import ConfigError
from framework.moments import NAMES as MOMENTS
from framework.registry import Registry
from framework.rig import Rig
from framework.schema import Config
from framework.training import Training, ceiling_settings


def parse_model(spec: str) -> tuple[str, str]:
    """``"mlp:f+c"`` -> ("mlp", "f+c")."""
    name, sep, inputs = spec.partition(":")
    if not sep or inputs not in ("f", "f+c"):
        raise ConfigError(f"study.models: '{spec}' must be NAME:f or NAME:f+c, e.g. mlp:f+c")
    return name, inputs


def check_models(specs: list[str], registry: Registry) -> None:
    """Every model of the study is a registered estimator that learns from stored samples (one
    that needs a simulator, as the oracle does, cannot be scored on them)."""
    if not specs:
        raise ConfigError("study.models: empty; allowed: one or more NAME:INPUTS, e.g. [mlp:f+c]")
    for spec in specs:
        plugin = registry.get("estimator", parse_model(spec)[0])
        if "rig" in plugin.requires:
            raise ConfigError(
                f"study.models: '{spec}': estimator '{plugin.name}' simulates transitions and "
                "cannot be scored on stored samples; allowed: estimators that learn from them"
            )


def _r(x: np.ndarray, y: np.ndarray) -> float:
    if np.std(x) == 0 or np.std(y) == 0:
        return 0.0
    return float(pearsonr(x, y).statistic)


def roc_auc_score(positive: np.ndarray, score: np.ndarray) -> float:
    """Area under the ROC curve: the probability that a positive sample scores above a
    negative one (the Mann-Whitney U statistic, normalised)."""
    positive = np.asarray(positive, dtype=bool)
    u = mannwhitneyu(score[positive], score[~positive]).statistic
    return float(u / (positive.sum() * (~positive).sum()))


def correlation_table(data: Dataset, ranges: np.ndarray) -> dict[str, float]:
    """Table I: Pearson r (eq. 10) of each normalised feature error, of f_hat (eq. 4), of the
    raw match count C(I) and of each criterion c(I) with the time to convergence."""
    fn = normalised_error(data.f, ranges)
    y = data.label.astype(float)
    table = {f"df_{name}": _r(fn[:, i], y) for i, name in enumerate(MOMENTS)}
    table["f_hat"] = _r(total_error(fn), y)
    table["C"] = _r(data.n.astype(float), y)
    table.update({name: _r(data.c[:, i], y) for i, name in enumerate(CRITERIA)})
    return table


def cost_scale(data: TrainingData) -> float:
    """The paper's cost normalisation: the largest time to convergence in the training runs."""
    return max(float(data.train.converged().label.max()), 1.0)


def evaluate(model: Any, data: TrainingData, scale: float) -> dict[str, Any]:
    """Table II row of one model: RMSE of the time to convergence on training and test runs,
    r on test runs (the converged runs: exact labels); and how well its success model tells
    the test runs that converge from those that do not (accuracy at 0.5, ROC AUC); RMSE
    also divided by ``scale`` (:func:`cost_scale`)."""
    row: dict[str, Any] = {}
    for part, ds in (("train", data.train.converged()), ("test", data.test.converged())):
        pred = model.estimate(ds.f, ds.c).time
        rmse = float(np.sqrt(np.mean((pred - ds.label) ** 2)))
        row[f"rmse_{part}"] = rmse / scale
        row[f"rmse_{part}_iterations"] = rmse
        if part == "test":
            row["r_test"] = _r(pred, ds.label.astype(float))
            row["_test_prediction"] = pred
    success = model.estimate(data.test.f, data.test.c).success
    converged = ~data.test.censored
    row["success_accuracy"] = float(np.mean((success >= 0.5) == converged))
    both = converged.any() and (~converged).any()
    row["success_auc"] = float(roc_auc_score(converged, success)) if both else float("nan")
    return row


def plot_estimates(
    path: Path,
    data: TrainingData,
    full: np.ndarray,
    partial: np.ndarray | None,
    model: str = "mlp",
):
    """Fig. 3: estimate (x) against true cost (y) of ``model`` with f(I) and c(I), and the
    regression lines of ``model`` with f(I) only and with f(I), c(I)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    y = data.test.converged().label.astype(float)
    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.scatter(full, y, s=8, marker="+", color="tab:blue", alpha=0.6, label=f"f(I), c(I) {model}")
    grid = np.linspace(0, max(full.max(), y.max()) * 1.05, 50)
    for pred, label, colour in ((full, "f(I), c(I)", "tab:blue"), (partial, "f(I)", "tab:red")):
        if pred is None or np.std(pred) == 0:
            continue
        slope, intercept = np.polyfit(pred, y, 1)
        r = _r(pred, y)
        ax.plot(
            grid,
            slope * grid + intercept,
            color=colour,
            label=f"regression {label} {model}, r={r:.2f}",
        )
    ax.plot(grid, grid, color="grey", lw=0.8, ls=":", label="estimate = true")
    ax.set_xlabel("estimated cost (iterations)")
    ax.set_ylabel("true cost (iterations)")
    ax.set_title("Estimated against true time to convergence (test runs)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    plt.close(fig)


def cross_validate(
    create: Any, folds: list[TrainingData], scale: float
) -> dict[str, float | list[float]]:
    """Cross-validation by run: every converged run is predicted by the model trained
    without its fold. ``r_cv`` is Pearson r over all those out-of-fold predictions (every
    converged run held out once, not one test set's few runs); ``r_cv_folds`` per fold."""
    preds, labels, per_fold = [], [], []
    for fold in folds:
        test = fold.test.converged()
        pred = create(fold).estimate(test.f, test.c).time
        preds.append(pred)
        labels.append(test.label.astype(float))
        per_fold.append(_r(pred, labels[-1]))
    pred, label = np.concatenate(preds), np.concatenate(labels)
    rmse = float(np.sqrt(np.mean((pred - label) ** 2)))
    return {
        "r_cv": _r(pred, label),
        "r_cv_folds": per_fold,
        "rmse_cv": rmse / scale,
        "rmse_cv_iterations": rmse,
    }


def run_study(
    registry: Registry,
    models: list[str],
    estimator_group: dict[str, Any],
    data: TrainingData,
    output_dir: Path,
    context: dict[str, Any],
    folds: list[TrainingData] | None = None,
    ceiling: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Train and evaluate ``models`` on ``data`` (and, given ``folds``, cross-validate them
    by run; given the label-noise ``ceiling`` of :mod:`framework.noise_ceiling`, report it as
    ``ceiling``); write ``estimator_report.json`` and ``fig3_estimates.png`` to ``output_dir``;
    return the report."""
    rows, predictions = [], {}
    scale = cost_scale(data)
    for spec in models:
        name, inputs = parse_model(spec)
        group = dict(estimator_group) if estimator_group.get("name") == name else {"name": name}
        group["inputs"] = inputs

        def create(d: TrainingData, group: dict = group) -> Any:
            return registry.create("estimator", group, training=lambda: d, **context)

        row = evaluate(create(data), data, scale)
        predictions[spec] = row.pop("_test_prediction")
        if folds:
            row.update(cross_validate(create, folds, scale))
        rows.append({"model": name, "inputs": inputs, **row})
    runs = data.train.runs
    report = {
        "table1": correlation_table(
            Dataset.concat([data.train, data.validation, data.test]).converged(), data.ranges
        ),
        "table2": rows,
        "samples": {
            "train": len(data.train),
            "validation": len(data.validation),
            "test": len(data.test),
        },
        "runs": {
            "total": len(runs),
            "converged": sum(r["status"] == "converged" for r in runs),
            "train": int(len(np.unique(data.train.run))),
            "validation": int(len(np.unique(data.validation.run))),
            "test": int(len(np.unique(data.test.run))),
        },
        "folds": len(folds or []),
        "cost_scale_iterations": scale,
        "censored_samples": int(
            sum(d.censored.sum() for d in (data.train, data.validation, data.test))
        ),
        "dataset": data.key,
    }
    if ceiling is not None:
        report["ceiling"] = ceiling
    atomic_write_json(output_dir / "estimator_report.json", report)
    figure = figure_model(list(predictions))
    if figure is not None:
        full, partial = predictions[f"{figure}:f+c"], predictions.get(f"{figure}:f")
        plot_estimates(output_dir / "fig3_estimates.png", data, full, partial, figure)
    return report


def figure_model(specs: list[str]) -> str | None:
    """The model Fig. 3 shows: the first listed with f(I) and c(I) (the network, in the
    default ``study.models``); its f-only variant (when listed) gives the second line."""
    with_c = [spec.partition(":")[0] for spec in specs if spec.endswith(":f+c")]
    return with_c[0] if with_c else None


def run_cost_study(cfg: Config, registry: Registry, output_dir: Path) -> dict[str, Any]:
    """``job=cost_study``: train and compare the estimators (Tables I-II, Fig. 3)."""
    cache = Cache(cfg.cache_dir)
    check_models(cfg.study.models, registry)
    if not 0.0 < cfg.training.test_fraction < 1.0:
        raise ConfigError(
            f"training.test_fraction: {cfg.training.test_fraction:g}; the study needs held-out "
            "runs (allowed: between 0 and 1)"
        )
    if cfg.study.folds == 1 or cfg.study.folds < 0:
        raise ConfigError(f"study.folds: {cfg.study.folds}; allowed: 0 (none) or 2 and more")
    ceiling_probes = ceiling_settings(cfg)  # a bad setting fails before any run is collected
    with Rig.build(cfg, registry) as rig:
        training = Training(cfg, rig, cache)
        data = training.data
        folds = None
        if cfg.study.folds:
            try:
                folds = data.cross_validation(
                    cfg.study.folds, cfg.training.validation_fraction, cfg.training.seed
                )
            except ValueError as exc:
                raise ConfigError(f"study.folds: {exc}") from None
        # after the checks: the replays take minutes
        ceiling = training.ceiling(ceiling_probes)
    report = run_study(
        registry,
        cfg.study.models,
        cfg.estimator,
        data,
        output_dir,
        {"cache": cache},
        folds,
        ceiling,
    )
    _print_report(report)
    return {
        "status": "completed",
        "reason": f"{len(report['table2'])} models evaluated on {report['runs']['test']} test runs",
        "report": "estimator_report.json",
        "table2": report["table2"],
    }


def _print_report(report: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    t1 = Table(title="Table I: Pearson r with the time to convergence")
    for name in report["table1"]:
        t1.add_column(name)
    t1.add_row(*(f"{r:.2f}" for r in report["table1"].values()))
    t2 = Table(title="Table II: estimators on held-out runs (costs normalised / in iterations)")
    cols = ("model", "inputs", "rmse_train", "rmse_test", "r_test", "rmse_test_iterations")
    cv = ("r_cv", "r_cv_folds") if report.get("folds") else ()
    for col in (*cols, *cv, "success_accuracy", "success_auc"):
        t2.add_column(col)
    for row in report["table2"]:
        folds = (
            (f"{row['r_cv']:.3f}", " ".join(f"{r:.2f}" for r in row["r_cv_folds"])) if cv else ()
        )
        t2.add_row(
            row["model"],
            row["inputs"],
            f"{row['rmse_train']:.4f}",
            f"{row['rmse_test']:.4f}",
            f"{row['r_test']:.3f}",
            f"{row['rmse_test_iterations']:.2f}",
            *folds,
            f"{row['success_accuracy']:.3f}",
            f"{row['success_auc']:.3f}",
        )
    console = Console(width=max(Console().width, 140))
    console.print(t1)
    console.print(t2)
    ceiling = report.get("ceiling")
    if ceiling and ceiling["r"] is None:
        console.print(
            f"label-noise ceiling of r: not measured ({ceiling['failed_probes']} of "
            f"{ceiling['probes']} replays did not converge, or the labels do not vary)"
        )
    elif ceiling:
        console.print(
            f"label-noise ceiling of r: {ceiling['r']:.3f} "
            f"(noise {ceiling['noise_std_iterations']:.1f}"
            f" iterations against a label spread of {ceiling['label_std_iterations']:.1f}; "
            f"{ceiling['probes']} replays of {ceiling['runs']} runs, "
            f"{ceiling['failed_probes']} did not converge)"
        )
