"""``swarm-nf``: train headless, run the ROS 2 nodes, compare learning curves, list scenarios.

Every command is a plain function returning an exit code; bad input prints one ``ERROR:`` line
and returns 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from swarm_nf_ros.bag.mcap_file import COMPRESSIONS
from swarm_nf_ros.config import BaselineConfig, ScenarioConfig
from swarm_nf_ros.errors import EXIT_BAD_INPUT, ConfigError, SwarmNfError
from swarm_nf_ros.results import read_results
from swarm_nf_ros.scenarios import SCENARIOS, resolve

__all__ = ["main"]


def _error(message: str) -> int:
    print(f"ERROR: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group()
    src.add_argument("--scenario", metavar="NAME", help="a preset (see `swarm-nf scenarios`)")
    src.add_argument("--config", metavar="FILE.yaml", help="a scenario file")
    p.add_argument("--episodes", type=int, metavar="E", help="episodes per run")
    p.add_argument("--seed", type=int, metavar="S", help="seed of run 0 (run r uses S + r)")
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="override one field, e.g. learner.gamma=0.99 (repeatable)",
    )


def _add_scenario_source_args(p: argparse.ArgumentParser) -> None:
    """--scenario or --config, and --set: a scenario without a run's --episodes and --seed."""
    src = p.add_mutually_exclusive_group()
    src.add_argument("--scenario", metavar="NAME", help="a preset (see `swarm-nf scenarios`)")
    src.add_argument("--config", metavar="FILE.yaml", help="a scenario file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one field (repeatable)")


def _scenario(args: argparse.Namespace, **experiment: Any) -> ScenarioConfig:
    """The scenario the arguments name: --scenario or --config, --set, --episodes, --seed."""
    return resolve(
        args.scenario, args.config, args.set,
        episodes=getattr(args, "episodes", None), seed=getattr(args, "seed", None), **experiment,
    )


def _port(text: str) -> int:
    """A TCP port for argparse: 0-65535 (0: any free port)."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port {port} is not in 0-65535")
    return port


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _writable_dir(path: Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".write-test"
        probe.write_bytes(bytes(4096))  # an empty file fits even on a full disk
        probe.unlink()
    except OSError as exc:
        raise SwarmNfError(f"{path}: output folder is not writable ({exc.strerror or exc})") from None


def _baseline(args: argparse.Namespace) -> BaselineConfig | None:
    """The tabular baseline ``--learner`` names, with ``--alpha``, ``--trace-decay`` and
    ``--q-init``; None for the fuzzy actor-critic."""
    given = {k: v for k, v in (("alpha", args.alpha), ("trace_decay", args.trace_decay),
                               ("q_init", args.q_init)) if v is not None}
    if args.learner == "fuzzy":
        if given:
            flag = "--" + next(iter(given)).replace("_", "-")
            raise SwarmNfError(f"{flag}: only for --learner qlearning or sarsa")
        return None
    try:
        return BaselineConfig(algorithm=args.learner, **given)
    except ConfigError as exc:
        raise ConfigError(f"--{exc}".replace("_", "-", 1)) from None


def cmd_train(args: argparse.Namespace) -> int:
    from swarm_nf_ros.train import train

    baseline = _baseline(args)
    scenario = _scenario(args, runs=args.runs)
    if baseline is not None:
        from swarm_nf_ros.baselines.runner import check_baseline

        check_baseline(scenario, baseline)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = Path(args.out) if args.out else Path("out") / f"{scenario.name}-{stamp}"
    if (out / "results.json").exists():
        raise SwarmNfError(f"{out / 'results.json'} exists already, not overwriting")
    _writable_dir(out)
    exp = scenario.experiment
    learner = "fuzzy actor-critic" if baseline is None else (
        f"{baseline.algorithm} (alpha {baseline.alpha}"
        + (f", lambda {baseline.trace_decay}" if baseline.algorithm == "sarsa" else "")
        + f", Q init {scenario.learner.v_init if baseline.q_init is None else baseline.q_init})")
    print(
        f"{scenario.name}: {exp.runs} run(s) x {exp.episodes} episodes, seed {exp.seed}, "
        f"{scenario.world.n_agents} agent(s), swarm rewards {'on' if scenario.rewards.swarm else 'off'}"
        f", {learner}"
    )
    results = train(scenario, out, args.workers, progress=not args.quiet, baseline=baseline)
    summary = results["summary"]
    print(f"wrote {out / 'results.json'} ({results['wall_s']:.1f} s)")
    if not args.no_plots:
        from swarm_nf_ros.plots import write_figures

        for path in write_figures(results, out):
            print(f"wrote {path}")
    arrivals = summary["greedy_last_arrival"]
    print(
        f"greedy last arrival per run: {arrivals} (shortest {max(summary['shortest_steps'])}); "
        f"first trial with mean < 100: {summary['first_episode_mean_below_100']}; "
        f"capped episodes: {summary['capped_episodes']}"
    )
    if summary["mean_greedy_in_band"] is not None:
        print(
            f"greedy in-band fraction (mean over runs): {summary['mean_greedy_in_band']}; "
            f"per agent: {summary['mean_greedy_agent_in_band']}; first in band at step "
            f"{summary['median_greedy_meet_step']} (median; never in "
            f"{summary['runs_greedy_never_met']} run(s)), in band from then on: "
            f"{summary['mean_greedy_in_band_after_meeting']}"
        )
    return 0


def _check_initial_learners(scenario: ScenarioConfig) -> None:
    """``experiment.init_from`` (or a pretraining, refused) as the agents will read it, before
    any node starts: a missing or corrupt learner is one line here, not one per agent process."""
    from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
    from swarm_nf_ros.ros.params import initial_learner

    for i in range(scenario.world.n_agents):
        path = initial_learner(scenario, i)
        if path:
            FuzzyActorCritic.load(path, scenario.learner)


def cmd_run(args: argparse.Namespace) -> int:
    from swarm_nf_ros.ros.launch import (
        LaunchOptions,
        check_bag_name,
        check_capacity,
        launch,
        memory_available_mib,
    )

    if args.foxglove is not None and args.in_process:
        raise SwarmNfError("--foxglove starts the bridge as a process of its own: it runs "
                           "without --in-process")
    scenario = _scenario(args)
    check_capacity(scenario.world.n_agents, args.in_process, memory_available_mib())
    _check_initial_learners(scenario)
    world_params = _world_params(args)
    if args.bag_name is not None and not args.no_record:
        check_bag_name(args.bag_name)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = Path(args.out) if args.out else Path("out") / f"run-{scenario.name}-{stamp}"
    if (out / "run.json").exists():
        raise SwarmNfError(f"{out / 'run.json'} exists already, not overwriting")
    _writable_dir(out)
    opts = LaunchOptions(
        scenario=scenario,
        scenario_name=None if args.config else (args.scenario or "paper-b-swarm"),
        config=args.config,
        overrides=tuple(args.set),
        out_dir=out,
        in_process=args.in_process,
        progress=not args.quiet,
        world_params=world_params,
        bag_root=None if args.no_record else Path(args.bag_root),
        bag_name=args.bag_name or "",
        background_recorder=not args.foreground_recorder,
        allow_foreign_publishers=args.allow_foreign_publishers,
        recorder_params={"bag_compression": args.bag_compression},
        foxglove=None if args.foxglove is None else {
            "port": args.foxglove, "address": args.foxglove_address,
            "backlog": args.foxglove_backlog},
        respawn=_respawn_limit(args),
        agent_params=_agent_params(args),
    )
    code = launch(opts)
    if code == 0 and not args.no_eval:
        _evaluate_run(scenario, out)
    return code


def _world_params(args: argparse.Namespace) -> dict[str, Any]:
    """``--mode``, ``--action-timeout`` and ``--recorder-window``, checked as the world checks
    them (its LockstepConfig) before any node starts; an error names the flag."""
    from swarm_nf_ros.ros.lockstep import LockstepConfig

    flags = {"mode": args.mode, "action_timeout": args.action_timeout,
             "recorder_window": args.recorder_window}
    params = {k: v for k, v in flags.items() if v is not None}
    try:
        LockstepConfig(**params)
    except ConfigError as exc:  # "action_timeout: must be ..."
        raise ConfigError(f"--{exc}".replace("_", "-", 1)) from None
    return params


def _agent_params(args: argparse.Namespace) -> dict[str, Any]:
    """``--diagnostics-every K``: K >= 1 (1, every update, is the agents' default)."""
    if args.diagnostics_every is None:
        return {}
    if args.diagnostics_every < 1:
        raise SwarmNfError(f"--diagnostics-every: must be >= 1, got {args.diagnostics_every}")
    return {"diagnostics_every": args.diagnostics_every}


def _respawn_limit(args: argparse.Namespace) -> int:
    """``--respawn K``: K >= 0, and only for nodes as processes."""
    if args.respawn < 0:
        raise SwarmNfError(f"--respawn: must be >= 0, got {args.respawn}")
    if args.respawn and args.in_process:
        raise SwarmNfError("--respawn restarts agent processes: not with --in-process")
    return int(args.respawn)


def _evaluate_run(scenario: ScenarioConfig, out: Path) -> None:
    """What the agents learned: one greedy episode of the learners they saved (headless, the
    same world and learner code), printed, in ``greedy.json`` and drawn beside run.json."""
    import json

    from swarm_nf_ros.config import to_mapping
    from swarm_nf_ros.plots import plot_routes
    from swarm_nf_ros.train import evaluate_saved
    from swarm_nf_ros.world import make_world

    paths = [out / "learners" / f"agent_{i}.npz" for i in range(scenario.world.n_agents)]
    if not all(p.exists() for p in paths):
        print("no greedy evaluation: an agent saved no learner", file=sys.stderr)
        return
    ep = evaluate_saved(scenario, paths)
    shortest = make_world(scenario.world, scenario.rewards, scenario.learner.gamma).shortest_steps()
    greedy = {"arrivals": ep.arrivals, "shortest_steps": shortest,
              "in_band_fraction": ep.in_band_fraction, "route": ep.route}
    (out / "greedy.json").write_text(json.dumps(greedy))
    assert ep.route is not None
    png = plot_routes(ep.route, to_mapping(scenario), out / "routes_greedy.png",
                      f"{scenario.name}: greedy routes of the learners the agents saved")
    band = "-" if ep.in_band_fraction is None else f"{ep.in_band_fraction:.2f}"
    print(f"greedy evaluation of the saved learners: arrival step per agent {ep.arrivals} "
          f"(shortest {shortest}), in-band fraction {band}; wrote {png}")


def _out(text: str) -> bool:
    """Print ``text``; False if the reader has gone (``| head``): not an error, so the command
    ends quietly, as Unix tools do."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        # What is still buffered would fail again at exit: send it nowhere.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return False
    return True


def cmd_bag(args: argparse.Namespace) -> int:
    """Bag inspection. What reads is printed; then whatever was wrong (damage, messages that do
    not decode, no metadata) is one ERROR line and exit 2 (docs/bags.md, damaged bags)."""
    from swarm_nf_ros.bag import commands

    path = Path(args.path)
    damage: list[str] = []
    if args.bag_command == "info":
        text, damage = commands.info(path)
        _out(text)
    elif args.bag_command == "episodes":
        rows, damage = commands.episodes(path)
        _out(commands.episodes_text(rows, "json" if args.json else "csv" if args.csv else "text"))
    elif args.bag_command == "export":
        text, damage = commands.export(path, args.topic, "json" if args.json else "csv")
        if text:
            _out(text)
    elif args.bag_command == "plot":
        from swarm_nf_ros.bag.plot import plot_bag

        written, damage = plot_bag(path, Path(args.out or "."), args.episodes)
        if written:
            _out("\n".join(f"wrote {p}" for p in written))
    elif args.bag_command == "recover":
        _out(commands.recover_command(path, Path(args.out)))
    if damage:
        return _error("; ".join(damage))
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """Learning curves of several results.json files in one PNG (the paper's Fig. 7)."""
    from swarm_nf_ros.plots import plot_learning_curve

    paths = [Path(p) for p in args.results]
    labels = list(args.label or [])
    if labels and len(labels) != len(paths):
        raise SwarmNfError(f"--label: give one per results file ({len(paths)}), got {len(labels)}")
    curves: dict[str, Sequence[Sequence[int]]] = {}
    shortest: list[int] = []
    panels: list[tuple[Any, Any, str]] = []
    for i, path in enumerate(paths):
        data = read_results(path)
        label = labels[i] if labels else str(data.get("scenario") or path.parent.name)
        while label in curves:
            label += "'"
        curves[label] = [r["episode_steps"] for r in data["runs"]]
        shortest += list(data.get("summary", {}).get("shortest_steps") or [])
        if not 0 <= args.run < len(data["runs"]):
            raise SwarmNfError(f"--run {args.run}: {path} holds runs 0-{len(data['runs']) - 1}")
        chosen = data["runs"][args.run]
        if chosen.get("greedy_route") and "config" in data:
            panels.append((chosen["greedy_route"], data["config"],
                           f"{label}: run {args.run} (seed {chosen.get('seed')}), greedy"))
    out = Path(args.out)
    if out.parent and not out.parent.is_dir():
        raise SwarmNfError(f"{out.parent}: output folder does not exist")
    plot_learning_curve(curves, out, args.title)
    print(f"wrote {out}")
    if args.routes:
        from swarm_nf_ros.plots import plot_routes_panels

        if len(panels) != len(paths):
            raise SwarmNfError("--routes: a results file holds no greedy route")
        plot_routes_panels(panels, Path(args.routes), "Routes after training")
        print(f"wrote {args.routes}")
    threshold = args.threshold or (2 * max(shortest) if shortest else 100)
    _print_convergence(curves, threshold, args.window)
    return 0


def _print_convergence(
    curves: dict[str, Sequence[Sequence[int]]], threshold: float, window: int
) -> None:
    """Per file and run: mean steps per trial, and the first trial at which the mean of the
    ``window`` trials ending there is at or below ``threshold``; with two files, permutation
    p-values of the differences."""
    from swarm_nf_ros.stats import permutation_p, trials_to_reach

    print(f"convergence: first trial at which the mean of the {window} trials ending there "
          f"is <= {threshold:g} steps "
          f"(never: shown as -, counted as the trial count + 1 in the test)")
    means: dict[str, list[float]] = {}
    reach: dict[str, list[float]] = {}
    for label, runs in curves.items():
        means[label] = [sum(r) / len(r) for r in runs]
        hits = [trials_to_reach(r, threshold, window) for r in runs]
        reach[label] = [float(h if h is not None else len(r) + 1) for h, r in zip(hits, runs)]
        shown = " ".join("-" if h is None else str(h) for h in hits)
        ordered = sorted(reach[label])
        median = (ordered[(len(ordered) - 1) // 2] + ordered[len(ordered) // 2]) / 2
        print(f"  {label}: trials to converge per run [{shown}], median {median:g}; mean steps "
              f"per trial per run [{' '.join(f'{m:.0f}' for m in means[label])}]")
    if len(curves) == 2:
        a, b = list(curves)
        print(f"  {a} vs {b}: permutation p (two-sided, difference of means over runs): "
              f"trials to converge {permutation_p(reach[a], reach[b]):.3g}, "
              f"mean steps per trial {permutation_p(means[a], means[b]):.3g}")


def cmd_arena(args: argparse.Namespace) -> int:
    from swarm_nf_ros.config import to_mapping
    from swarm_nf_ros.plots import plot_arena
    from swarm_nf_ros.world import make_world

    scenario = resolve(args.scenario, args.config, args.set)
    out = Path(args.out)
    _writable_dir(out.parent)
    w = scenario.world
    shortest = make_world(w, scenario.rewards, scenario.learner.gamma).shortest_steps()
    plot_arena(to_mapping(scenario), out, f"{scenario.name}: {w.width} x {w.height} {w.space}")
    print(f"{scenario.name}: {w.space} {w.width} x {w.height}, {len(w.obstacles)} obstacle(s), "
          f"{len(w.walls)} wall segment(s), starts {list(w.starts)}, shortest routes "
          f"{shortest} steps; wrote {out}")
    return 0


def cmd_layout(args: argparse.Namespace) -> int:
    from swarm_nf_ros.foxglove_layout import layout_json, write_layout

    scenario = resolve(args.scenario, args.config, args.set)
    if args.out is None:
        sys.stdout.write(layout_json(scenario))
        return 0
    write_layout(scenario, Path(args.out))
    print(f"{scenario.name}: a Foxglove layout for {scenario.world.n_agents} agent(s); "
          f"wrote {args.out}")
    return 0


def cmd_scenarios(_args: argparse.Namespace) -> int:
    width = max(len(n) for n in SCENARIOS)
    for name, s in SCENARIOS.items():
        print(f"{name:<{width}}  {s.description}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swarm-nf",
        description="Neuro-fuzzy actor-critic swarm learning (Kuremoto et al.) on ROS 2.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("train", help="train headless: R runs of E episodes, results and PNGs")
    _add_scenario_args(p)
    p.add_argument("--runs", type=int, metavar="R", help="independent runs (default 10)")
    p.add_argument("--out", metavar="DIR", help="output folder (default out/<scenario>-<time>)")
    p.add_argument("--workers", type=int, metavar="W", help="processes (default: all cores)")
    p.add_argument("--no-plots", action="store_true", help="write results.json only")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--learner", choices=["fuzzy", "qlearning", "sarsa"], default="fuzzy",
                   help="the paper's fuzzy actor-critic (default), or a tabular baseline over "
                   "the grid cells through the PettingZoo env: Q-learning or SARSA(lambda)")
    p.add_argument("--alpha", type=float, metavar="A",
                   help="baselines: learning rate (default 0.5; screened per preset: docs/baselines.md)")
    p.add_argument("--trace-decay", type=float, metavar="L", help="sarsa: lambda (default 0.9)")
    p.add_argument("--q-init", type=float, metavar="Q",
                   help="baselines: initial Q values (default: learner.v_init)")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser(
        "run", help="run the ROS 2 system: the world node and one node per agent, in lockstep"
    )
    _add_scenario_args(p)
    p.add_argument("--in-process", action="store_true",
                   help="all nodes on one executor in this process (default: one process each)")
    p.add_argument("--out", metavar="DIR", help="logs, learners, run.json (default out/run-...)")
    p.add_argument("--mode", choices=["lockstep", "realtime"], help="world stepping mode")
    p.add_argument("--action-timeout", type=float, metavar="S",
                   help="seconds before a missing action counts as stay")
    p.add_argument("--no-record", action="store_true", help="do not record a bag")
    p.add_argument("--recorder-window", type=int, metavar="STEPS",
                   help="steps the world may run ahead of what the recorder has written "
                   "(default 90, below the writers' 100-step history; 0: never wait for it)")
    p.add_argument("--bag-root", default="msg_bags", metavar="DIR",
                   help="folder of the bags (default msg_bags)")
    p.add_argument("--bag-name", metavar="NAME", help="bag name (default <scenario>-<time>)")
    p.add_argument("--bag-compression", choices=COMPRESSIONS, default=COMPRESSIONS[0],
                   help="chunk compression of the bag, done by the recorder's process "
                   "(default zstd)")
    p.add_argument("--foreground-recorder", action="store_true",
                   help="record at normal CPU priority (default, as processes: the recorder "
                   "runs in SCHED_IDLE once it has matched every topic, and the world waits "
                   "for it when it falls behind)")
    p.add_argument("--allow-foreign-publishers", action="store_true",
                   help="a node the publisher policy does not allow on a topic of the run is "
                   "logged and counted in run.json instead of stopping the run "
                   "(docs/security.md)")
    p.add_argument("--foxglove", nargs="?", type=_port, const=8765, metavar="PORT",
                   help="serve the run's topics live over the Foxglove WebSocket protocol on "
                   "PORT (default 8765; 0: any free port, named in logs/foxglove_bridge.log)")
    p.add_argument("--foxglove-address", default="127.0.0.1", metavar="ADDR",
                   help="address the Foxglove server binds to (default 127.0.0.1: this machine "
                   "only)")
    p.add_argument("--foxglove-backlog", type=_positive, default=1024, metavar="N",
                   help="messages the Foxglove server queues per client before it drops that "
                   "client's oldest (default 1024)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--diagnostics-every", type=int, metavar="K",
                   help="each agent publishes its diagnostics after every K updates of an "
                   "episode and after its last (default 1: every update)")
    p.add_argument("--respawn", type=int, default=0, metavar="K",
                   help="start a dead agent's process again from its latest checkpoint, at "
                   "most K times per agent; the world holds the lockstep meanwhile")
    p.add_argument("--no-eval", action="store_true",
                   help="skip the greedy evaluation of the saved learners after the run")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("bag", help="inspect a recorded bag (folder or .mcap)")
    bag = p.add_subparsers(dest="bag_command", required=True, metavar="BAG_COMMAND")
    q = bag.add_parser("info", help="files, size, duration, topics, counts; scenario, agents")
    q.add_argument("path")
    q = bag.add_parser("episodes", help="per episode: steps, arrivals, in-band fraction, rewards")
    q.add_argument("path")
    fmt = q.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true")
    fmt.add_argument("--csv", action="store_true")
    q = bag.add_parser("plot", help="PNGs: learning curve, routes, fuzzy-net growth, distance")
    q.add_argument("path")
    q.add_argument("--out", metavar="DIR", help="folder for the PNGs (default .)")
    q.add_argument("--episodes", metavar="1,300,2000", help="episodes whose routes to draw")
    q = bag.add_parser("export", help="one topic, a row per message: CSV or JSON Lines")
    q.add_argument("path")
    q.add_argument("--topic", required=True)
    fmt = q.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true", help="CSV with a header line (the default)")
    fmt.add_argument("--json", action="store_true", help="one JSON object per message and line")
    q = bag.add_parser("recover", help="rebuild a valid bag from a damaged one")
    q.add_argument("path", metavar="BROKEN")
    q.add_argument("out", metavar="OUT")
    p.set_defaults(func=cmd_bag)
    p = sub.add_parser(
        "compare", help="learning curves of two or more results.json files in one PNG (Fig. 7)"
    )
    p.add_argument("results", nargs="+", metavar="RESULTS.json", help="results.json files")
    p.add_argument("--out", required=True, metavar="FILE.png", help="the figure to write")
    p.add_argument("--label", action="append", metavar="TEXT",
                   help="legend label, one per file in order (default: the scenario names)")
    p.add_argument("--title", default="Individual vs swarm learning (steps per trial)",
                   help="figure title")
    p.add_argument("--routes", metavar="FILE.png",
                   help="also draw each file's greedy routes side by side (Fig. 13, 14)")
    p.add_argument("--run", type=int, default=0, metavar="R",
                   help="whose greedy routes --routes draws (default run 0)")
    p.add_argument("--threshold", type=float, metavar="STEPS",
                   help="convergence level in steps (default: twice the longest shortest route)")
    p.add_argument("--window", type=int, default=50, metavar="N",
                   help="trials in the moving mean of the convergence test (default 50)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("arena", help="draw a scenario's arena (walls, goals, starts) as a PNG")
    _add_scenario_source_args(p)
    p.add_argument("--out", required=True, metavar="FILE.png", help="the picture to write")
    p.set_defaults(func=cmd_arena)

    p = sub.add_parser("layout", help="a Foxglove layout for a scenario's agents and arena, "
                       "for its bags and its live view")
    _add_scenario_source_args(p)
    p.add_argument("--out", metavar="FILE.json", help="the layout to write (default: stdout)")
    p.set_defaults(func=cmd_layout)

    p = sub.add_parser("scenarios", help="list the presets")
    p.set_defaults(func=cmd_scenarios)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line error or the help
        return int(exc.code or 0)
    try:
        return int(args.func(args))
    except SwarmNfError as exc:
        return _error(str(exc))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def script() -> None:
    """The console script: everything is written and closed when main() returns, so the
    process ends at once, without waiting on DDS teardown (see swarm_nf_ros.ros.runtime)."""
    import faulthandler
    import signal

    faulthandler.register(signal.SIGUSR1)  # `kill -USR1 <pid>` prints every thread's stack
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    script()
