"""The command line, one argparse parser: ``python -m framework VERB ...``.

run [overrides]        one run (Hydra composes the overrides; add -m for a sweep; run --help is
                       Hydra's help)
plugins [--plugin M]   every registered plugin: kind, name, where it comes from (and those of
                       the modules M, as a run's plugins=[M])
report SWEEP_DIR       rebuild a sweep's summary.csv, summary.md, statistics and figures
view PATH...           open the recordings of runs / sweeps / .rrd files in one Rerun Viewer

A bad argument is one line on stderr (what is wrong; the verb's usage) and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

from framework.errors import UserError

PROG = "python -m framework"


class OneLineParser(argparse.ArgumentParser):
    """argparse, with its errors on one line (argparse prints the usage, then the error)."""

    def error(self, message: str) -> NoReturn:
        usage = " ".join(self.format_usage().split())
        self.exit(2, f"error: {message}; {usage}\n")


def parser() -> argparse.ArgumentParser:
    top = OneLineParser(prog=PROG, description="Large-view visual servoing: runs, sweeps, reports.")
    verbs = top.add_subparsers(dest="verb", metavar="{run,plugins,report,view}", required=True)
    verbs.add_parser(
        "run",
        help="one run, or a sweep with -m (Hydra overrides; run --help is Hydra's help)",
        add_help=False,
    )
    plugins = verbs.add_parser("plugins", help="every registered plugin: kind, name, source")
    plugins.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="also an importable module's plugins (as a run's plugins=[MODULE]; repeatable)",
    )
    report = verbs.add_parser("report", help="rebuild a sweep's summary, statistics and figures")
    report.add_argument("sweep_dir", metavar="SWEEP_DIR", help="a sweep (or run) directory")
    report.add_argument("--no-plots", action="store_true", help="summary and statistics only")
    report.add_argument(
        "--baseline",
        metavar="STRATEGY",
        help="ratios of iterations against this strategy (default: the sweep's own setting)",
    )
    view = verbs.add_parser("view", help="open recordings in one Rerun Viewer")
    view.add_argument("paths", nargs="+", metavar="PATH", help="run or sweep directories, .rrd")
    view.add_argument("--print", action="store_true", help="print the viewer command only")
    for sub in verbs.choices.values():
        sub.__class__ = OneLineParser  # one-line errors in every verb too
    top.verbs = verbs.choices
    return top


def _plugins(modules: list[str]) -> int:
    from rich.console import Console
    from rich.table import Table

    from framework.registry import load_registry

    registry = load_registry(modules)
    table = Table(title="registered plugins")
    for col in ("kind", "name", "source", "description"):
        table.add_column(col)
    for spec in registry.specs():
        table.add_row(spec.kind, spec.name, spec.source, spec.description)
    Console(width=max(Console().width, 140)).print(table)
    return 0


def main(argv: list[str] | None = None) -> int:
    """The command line; Ctrl-C, SIGTERM or SIGHUP before a run has begun (the checks, Hydra
    composing the config) or between a sweep's jobs ends the process with one line and exit
    130 (a run that has begun closes itself: :func:`framework.app.hydra_main`)."""
    from framework.signals import exits_on_interrupt

    with exits_on_interrupt():
        return _main(argv)


def _main(argv: list[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "run":  # Hydra's own command line, untouched
        from framework.app import hydra_main

        sys.argv = [f"{sys.argv[0]} run", *argv[1:]]
        hydra_main()
        return 0
    top = parser()
    args, unknown = top.parse_known_args(argv)
    verb = top.verbs[args.verb]  # its errors come with its usage, not the top level's
    if unknown:
        verb.error(f"unrecognized arguments: {' '.join(unknown)}")
    if getattr(args, "baseline", None) == "":
        verb.error("argument --baseline: empty; allowed: a strategy's name")
    try:
        if args.verb == "plugins":
            return _plugins(args.plugin)
        if args.verb == "report":
            from framework.report import report

            return report(args.sweep_dir, plots=not args.no_plots, baseline=args.baseline)
        from framework.viewer import view

        return view(args.paths, dry_run=args.print)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
