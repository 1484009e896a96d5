"""``swarm-nf sweep SPEC --out DIR``: the cells not yet done, on the engine, into DIR.

A cell already in ``DIR/cells/`` under its key is skipped. Any other is run, and each result
is written as it comes back, so a sweep stopped at any point loses only the cells that were
running. A cell whose earlier result no longer matches (its SPEC entry or the code changed) is
run again, and the manifest keeps why, for the report.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_nf_ros.config import to_mapping
from swarm_nf_ros.sweep.progress import cell_progress
from swarm_nf_ros.sweep.spec import SweepSpec, load_spec
from swarm_nf_ros.sweep.store import (
    CellEntry,
    CellStore,
    Manifest,
    cell_key,
    key_digest,
    what_changed,
)
from swarm_nf_ros.sweep.version import code_version

__all__ = ["Plan", "SweepOutcome", "plan", "run_sweep"]


@dataclass
class Plan:
    manifest: Manifest
    todo: dict[str, tuple[dict[str, Any], dict[str, Any]]]
    """Per digest still to run: its key and its scenario."""
    reused: int
    superseded: int


@dataclass(frozen=True)
class SweepOutcome:
    cells: int
    reused: int
    ran: int
    failed: int


def plan(spec: SweepSpec, store: CellStore, identity: dict[str, Any]) -> Plan:
    """Every cell of ``spec`` with its digest: done ones found in ``store``, the rest to run."""
    previous = Manifest.previous(store.root, spec.name)
    entries: list[CellEntry] = []
    todo: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {}
    reused = superseded = 0
    for cell in spec.cells:
        key = cell_key(cell, identity)
        digest = key_digest(key)
        row = cell.row
        entry = CellEntry(row.label, row.variant, row.scenario, cell.seed, digest)
        before = previous.get((row.variant, row.scenario, cell.seed))
        if before is not None and before.get("digest") == digest:
            entry.superseded = list(before.get("superseded") or [])
        elif before is not None:
            old = store.get(str(before.get("digest")))
            entry.superseded = [what_changed(old["key"], key) if old is not None else
                                "its earlier result is gone or was never finished"]
            superseded += old is not None
        if store.get(digest) is not None:
            entry.state = "done"
            reused += 1
        elif digest not in todo:
            todo[digest] = (key, to_mapping(cell.config))
        entries.append(entry)
    return Plan(Manifest(store.root, spec, entries), todo, reused, superseded)


def run_sweep(
    spec_path: Path,
    out: Path,
    address: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    say: Callable[[str], None] = print,
) -> SweepOutcome:
    """Run what is missing of the sweep ``spec_path`` into ``out``."""
    from swarm_nf_ros.sweep.engine import open_engine

    spec = load_spec(spec_path)
    code = code_version()
    identity = code.identity()
    store = CellStore(out)
    p = plan(spec, store, identity)
    manifest = p.manifest
    manifest.write()
    total = len(manifest.entries)
    changed = f" ({p.superseded} because their SPEC entry or the code changed)" \
        if p.superseded else ""
    say(f"{spec.name}: {total} cells, {p.reused} done before, {len(p.todo)} to run{changed}; "
        f"{code.short()}")
    if not p.todo:
        return SweepOutcome(total, p.reused, 0, 0)
    by_digest: dict[str, list[CellEntry]] = {}
    for entry in manifest.entries:
        by_digest.setdefault(entry.digest, []).append(entry)
    ran = failed = 0
    with open_engine(address, workers) as engine:
        good = engine.check_workers(identity, say)
        say(f"{spec.name}: on {engine.address}, {good} worker(s)")
        for digest, (_, config) in p.todo.items():
            engine.submit(digest, config, identity)
        bar = cell_progress(len(p.todo), spec.name) if progress else None
        try:
            while engine.pending:
                outcomes = engine.wait(1.0, say)
                done_now = failed_now = 0
                for outcome in outcomes:
                    entries = by_digest[outcome.digest]
                    if outcome.result is not None:
                        data = json.loads(outcome.result)
                        worker = {"address": outcome.worker, "host": data.get("host"),
                                  "pid": data.get("pid")}
                        store.put(outcome.digest, p.todo[outcome.digest][0], data["run"],
                                  worker, code.commit)
                        for entry in entries:
                            entry.state, entry.error = "done", None
                        done_now += 1
                    else:
                        for entry in entries:
                            entry.state, entry.error = "failed", outcome.error
                        say(f"failed: {entries[0].label} seed {entries[0].seed}: "
                            f"{outcome.error}")
                        failed_now += 1
                if outcomes:
                    manifest.write()
                ran += done_now
                failed += failed_now
                if bar is not None:
                    bar.update(done_now, failed_now, engine.running())
        except BaseException:
            engine.cancel()
            raise
        finally:
            if bar is not None:
                bar.close()
            manifest.write()
    say(f"{spec.name}: {ran} cell(s) run, {failed} failed; "
        f"{sum(e.state == 'done' for e in manifest.entries)} of {total} done in {out}")
    return SweepOutcome(total, p.reused, ran, failed)
