"""What ``swarm-nf run --foxglove`` costs the lockstep: world steps/s of the same run

* **plain**: as processes, not recorded, no bridge;
* **bridge**: with ``--foxglove`` and no client connected;
* **+reader**: a WebSocket client subscribed to every channel, reading all it gets;
* **+stalled**: a client subscribed to every channel that never reads (a 4 KiB receive buffer),

interleaved ``--repeat`` times; it prints the medians and each kind's rate against plain
measured in the same run, the bridge's closing log line of each kind's last run, and for the
stalled client what the bridge's summary says it dropped for it, in each run.

    python benchmarks/bench_foxglove.py [--episodes 8] [--scenario paper-b-swarm] [--repeat 3]
        [--backlog N]

``--backlog`` is the bridge's outbox per client (``--foxglove-backlog``, default the run's own).
The stalled client's socket buffers hold some MiB before its outbox fills, so a short run may
drop nothing for it.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

KINDS = ("plain", "bridge", "+reader", "+stalled")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _client(port: int, stalled: bool, deadline: float) -> ClientConnection:
    while True:
        sock = socket.socket()
        if stalled:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        try:
            sock.connect(("127.0.0.1", port))
            break
        except ConnectionRefusedError:
            sock.close()
            if time.monotonic() > deadline:
                raise SystemExit("the bridge never listened") from None
            time.sleep(0.05)
    ws = connect(f"ws://127.0.0.1:{port}", sock=sock, subprotocols=["foxglove.websocket.v1"],
                 max_queue=1 if stalled else 64, legacy=True)
    channels: dict[str, int] = {}
    while len(channels) < 10:
        msg = json.loads(ws.recv(timeout=30))
        if msg["op"] == "advertise":
            channels.update({c["topic"]: c["id"] for c in msg["channels"]})
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": k, "channelId": cid} for k, cid in enumerate(channels.values(), 1)]}))
    return ws


def _drain(ws: ClientConnection, counter: list[int]) -> None:
    try:
        while True:
            ws.recv()
            counter[0] += 1
    except (ConnectionClosed, OSError):
        pass


def _run(kind: str, args: argparse.Namespace, tmp: Path, domain_id: int) -> tuple[float, str]:
    out = tmp / f"{kind}-{time.monotonic_ns()}"
    port = _free_port()
    cmd = [sys.executable, "-m", "swarm_nf_ros.cli", "run", "--scenario", args.scenario,
           "--episodes", str(args.episodes), "--set", "world.max_steps=400", "--no-record",
           "--no-eval", "--quiet", "--out", str(out)]
    if kind != "plain":
        cmd += ["--foxglove", str(port)]
        if args.backlog is not None:
            cmd += ["--foxglove-backlog", str(args.backlog)]
    proc = subprocess.Popen(cmd, env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    ws = None
    received = [0]
    try:
        if kind in ("+reader", "+stalled"):
            ws = _client(port, kind == "+stalled", time.monotonic() + 60)
            if kind == "+reader":
                threading.Thread(target=_drain, args=(ws, received), daemon=True).start()
        if proc.wait(timeout=600) != 0:
            raise SystemExit(f"{kind}: the run failed: {proc.stderr.read() if proc.stderr else ''}")
    finally:
        if proc.poll() is None:
            proc.kill()
        if ws is not None:
            ws.close()
    rate = json.loads((out / "run.json").read_text())["steps_per_s"]
    note = ""
    if kind != "plain":
        log = (out / "logs" / "foxglove_bridge.log").read_text()
        note = next((line.split("]: ", 1)[-1] for line in log.splitlines()
                     if "served " in line), "")
    return float(rate), note


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--scenario", default="paper-b-swarm")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--backlog", type=int, default=None)
    args = parser.parse_args(argv)
    rates: dict[str, list[float]] = {k: [] for k in KINDS}
    notes: dict[str, str] = {}
    stalled: list[tuple[int, int]] = []  # (dropped for the stalled client, forwarded)
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeat):
            for k, kind in enumerate(KINDS[r % len(KINDS):] + KINDS[:r % len(KINDS)]):
                rate, note = _run(kind, args, Path(tmp), 150 + k)
                rates[kind].append(rate)
                notes[kind] = note
                if kind == "+stalled":
                    stalled.append(_dropped(note))
    plain = statistics.median(rates["plain"])
    print(f"{args.scenario}, {args.episodes} trials (cap 400) as processes, not recorded; "
          f"world steps/s, median of {args.repeat} interleaved runs; bridge backlog "
          f"{args.backlog or 'default'}")
    print(f"{'kind':<10} {'steps/s':>8} {'/plain':>7}  runs")
    for kind in KINDS:
        med = statistics.median(rates[kind])
        print(f"{kind:<10} {med:>8.0f} {med / plain:>7.2f}  "
              f"{' '.join(f'{x:.0f}' for x in rates[kind])}")
    for kind in KINDS[1:]:
        print(f"{kind}: {notes[kind]}")
    print("the stalled client, per run: dropped / forwarded: "
          + ", ".join(f"{d} / {f} ({d / f:.0%})" if f else f"{d} / 0" for d, f in stalled))
    return 0


def _dropped(summary: str) -> tuple[int, int]:
    """(messages dropped for client 1, messages forwarded) from the bridge's summary line."""
    forwarded = re.search(r"forwarded (\d+) message", summary)
    dropped = re.search(r"dropped for slow clients: \d+ \(client 1 at [^:]+:\d+: (\d+)", summary)
    if forwarded is None:
        raise SystemExit(f"+stalled: no summary in the bridge's log: {summary!r}")
    return int(dropped[1]) if dropped else 0, int(forwarded[1])


if __name__ == "__main__":
    sys.exit(main())
