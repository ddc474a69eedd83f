"""Hydra callbacks (registered in ``conf/config.yaml`` under ``hydra.callbacks``).

:class:`SweepReport` writes the sweep's report (:func:`framework.report.build_report`) once
every job of a multirun has returned, whichever launcher ran them; with a remote launcher
(Slurm) it runs on the submitting machine, after the jobs. A sweep with a job that did not run
to an end (:data:`framework.report.FAILED_JOBS`) then exits with code 1.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from framework.cache import UNWRITABLE
from framework.errors import UserError

log = logging.getLogger(__name__)


class SweepReport(Callback):
    """``summary.csv``, ``summary.md`` and the figures in the sweep directory."""

    def __init__(self, plots: bool = True, baseline: str | None = None) -> None:
        self.plots, self.baseline = plots, baseline

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        """With ``overwrite=true``: the earlier sweep in the directory goes, now that Hydra
        has composed this one (a sweep Hydra refuses leaves the earlier one as it was)."""
        from framework.overrides import clear_earlier

        if bool(config.get("overwrite", False)):
            clear_earlier(Path(str(config.hydra.sweep.dir)))

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from framework.report import build_report

        sweep_dir = Path(str(config.hydra.sweep.dir))
        try:
            report = build_report(sweep_dir, plots=self.plots, baseline=self.baseline)
        except UserError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return
        except OSError as exc:
            if exc.errno not in UNWRITABLE:
                log.exception("the sweep report failed; rebuild it with: python -m framework "
                              "report %s", sweep_dir)  # fmt: skip
                return
            from framework.report import unwritable_report

            print(f"error: {unwritable_report(sweep_dir, exc)}", file=sys.stderr)
            sys.exit(2)
        except Exception:  # a bug in the report must not hide the jobs' results
            log.exception(
                "the sweep report failed; rebuild it with: python -m framework report %s", sweep_dir
            )
            return
        for warning in report.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        statuses = ", ".join(f"{n} {s}" for s, n in sorted(report.statuses.items()))
        print(f"sweep: {report.jobs} jobs ({statuses}); summary in {sweep_dir / 'summary.md'}")
        if report.failed:  # scripts and CI see it: a sweep whose jobs did not all run fails
            print(
                f"error: {report.failed} of {report.planned} jobs did not run to an end; see "
                f"{sweep_dir / 'summary.md'}",
                file=sys.stderr,
            )
            sys.exit(1)
