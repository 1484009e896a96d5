"""The ``swarm-nf sweep`` verbs, called from :mod:`swarm_nf_ros.cli`."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm_nf_ros.errors import SwarmNfError

__all__ = ["ENGINE_MISSING", "add_sweep_parser", "cmd_sweep"]

ENGINE_MISSING = (
    "swarm-nf sweep runs its cells on Dask distributed, which is not installed here: "
    "pip install 'swarm_nf_ros[sweep]' (in a checkout: pip install -e '.[sweep]')"
)


def add_sweep_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "sweep", help="scenarios x variants x seeds on Dask distributed, resumable; "
        "`sweep report DIR`: the tables and figures (docs/sweeps.md)")
    p.add_argument("spec", metavar="SPEC.yaml", help="the sweep's SPEC, or `report`")
    p.add_argument("dir", nargs="?", metavar="DIR", help="after `report`: the sweep's folder")
    p.add_argument("--out", metavar="DIR", help="the sweep's folder (cells, manifests, report)")
    p.add_argument("--address", metavar="tcp://HOST:PORT",
                   help="the scheduler of a running Dask cluster (default: a local cluster "
                   "on all cores)")
    p.add_argument("--workers", type=int, metavar="W",
                   help="local cluster: worker processes (default: one per core)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.spec == "report" and args.dir is not None:
        return _report(args)
    if args.dir is not None:
        raise SwarmNfError(f"sweep {args.spec}: unexpected {args.dir!r} (the folder is --out "
                           "DIR; `sweep report DIR` writes a report)")
    if args.out is None:
        raise SwarmNfError("sweep: --out DIR is required (where the cells and the report go)")
    if args.workers is not None and args.workers < 1:
        raise SwarmNfError(f"--workers: must be >= 1, got {args.workers}")
    if args.workers is not None and args.address is not None:
        raise SwarmNfError("--workers sizes the local cluster: not with --address")
    from swarm_nf_ros.sweep.spec import load_spec

    load_spec(args.spec)  # a bad SPEC is one line, before any engine starts
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise SwarmNfError(ENGINE_MISSING) from None
    from swarm_nf_ros.sweep.run import run_sweep

    outcome = run_sweep(Path(args.spec), Path(args.out), args.address, args.workers,
                        progress=not args.quiet)
    return 1 if outcome.failed else 0


def _report(args: argparse.Namespace) -> int:
    if args.out is not None or args.address is not None or args.workers is not None:
        raise SwarmNfError("sweep report DIR: writes into DIR and takes no --out, --address "
                           "or --workers")
    from swarm_nf_ros.sweep.report import write_report

    for path in write_report(Path(args.dir)):
        print(f"wrote {path}")
    return 0
