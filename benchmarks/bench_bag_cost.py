"""What recording costs one configuration, from many back-to-back pairs of runs.

The full benchmark (bench_ros.py) takes medians of a few runs per row; on a virtual machine whose
speed drifts by a factor of two within minutes that is not enough for the row nearest the
target (one agent as processes). This one repeats a single configuration: pairs of 3000-step
runs of ``swarm-nf run``, unrecorded and recorded, the order alternating from pair to pair so
that a drift favours neither, and prints each pair's cost next to its unrecorded rate, then the
median cost over all pairs and over the pairs at or above ``--fast`` steps/s.

    python benchmarks/bench_bag_cost.py [--agents 1] [--in-process] [--pairs 20] [--fast 3500]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_ros import _run_system  # noqa: E402

from swarm_nf_ros.ros.runtime import remove_stale_shm, use_fast_discovery  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=1)
    parser.add_argument("--in-process", action="store_true")
    parser.add_argument("--pairs", type=int, default=20)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--fast", type=float, default=3500,
                        help="also summarise the pairs whose unrecorded rate is at least this")
    args = parser.parse_args(argv)
    use_fast_discovery()
    base = 110 + os.getpid() % 20
    mode = "one process" if args.in_process else "processes"
    print(f"bag cost, N = {args.agents} {mode}, {args.pairs} pairs of {args.steps} steps "
          "(unrecorded, recorded; the order alternating)")
    pairs: list[tuple[float, float]] = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for k in range(args.pairs):
            rates = {}
            for j, record in enumerate((False, True) if k % 2 == 0 else (True, False)):
                run = _run_system(args.agents, args.steps, base + (2 * k + j) % 100,
                                  args.in_process, tmp, record)
                rates[record] = run["rate"]
            pairs.append((rates[False], rates[True]))
            print(f"{k + 1:>3}  unrecorded {rates[False]:7.0f}  recorded {rates[True]:7.0f}  "
                  f"cost {1 - rates[True] / rates[False]:5.0%}", flush=True)
    costs = [1 - b / a for a, b in pairs]
    print(f"median cost {statistics.median(costs):.0%} over {len(costs)} pairs "
          f"(range {min(costs):.0%}..{max(costs):.0%}; above 20% in {sum(c > 0.2 for c in costs)})")
    fast = [1 - b / a for a, b in pairs if a >= args.fast]
    if fast:
        print(f"median cost {statistics.median(fast):.0%} over the {len(fast)} pairs at "
              f">= {args.fast:.0f} steps/s unrecorded (above 20% in {sum(c > 0.2 for c in fast)})")
    remove_stale_shm()
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)  # no DDS teardown while peers vanish (see swarm_nf_ros.ros.runtime)
