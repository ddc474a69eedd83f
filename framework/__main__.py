"""Command line: ``python -m framework <verb> ...``.

run [overrides]        one run (Hydra; add -m for a sweep)
plugins                every registered plugin: kind, name, where it comes from
report SWEEP_DIR       rebuild a sweep's summary.csv, summary.md and figures from its jobs
view PATH...           open the recordings of runs / sweeps / .rrd files in one Rerun Viewer
                       (--print: print the viewer command instead)
"""

from __future__ import annotations

import sys

from framework.errors import UserError

USAGE = (
    "usage: python -m framework {run [hydra overrides] | plugins | report SWEEP_DIR"
    " | view [--print] PATH...}"
)


def _plugins() -> int:
    from rich.console import Console
    from rich.table import Table

    from framework.registry import load_registry

    table = Table(title="registered plugins")
    for col in ("kind", "name", "source", "description"):
        table.add_column(col)
    for spec in load_registry().specs():
        table.add_row(spec.kind, spec.name, spec.source, spec.description)
    Console(width=max(Console().width, 140)).print(table)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE, file=sys.stderr if not argv else sys.stdout)
        return 2 if not argv else 0
    verb, rest = argv[0], argv[1:]
    if verb == "run":
        from framework.app import hydra_main

        sys.argv = [f"{sys.argv[0]} run", *rest]
        hydra_main()
        return 0
    if verb == "plugins":
        if rest:
            print(f"error: 'plugins' takes no arguments, got {' '.join(rest)}", file=sys.stderr)
            return 2
        try:
            return _plugins()
        except UserError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    if verb == "report":
        from framework.report import main as report

        return report(rest)
    if verb == "view":
        from framework.viewer import main as view

        return view(rest)
    print(f"error: unknown verb '{verb}'; {USAGE}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
