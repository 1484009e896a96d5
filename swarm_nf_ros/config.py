"""Frozen, validated configuration: one dataclass per concern.

A scenario bundles a :class:`LearnerConfig` (Eq. 1-12 and Table I), a :class:`WorldConfig`
(arena, starts, goals, step cap), a :class:`RewardConfig` (rewards and Eq. 13-15) and an
:class:`ExperimentConfig` (runs, episodes, seed). Every field is checked when the object is built,
so a bad value fails at load time with a message naming the field, never later in a run.

YAML files have one mapping per concern, and may name a preset to start from::

    scenario: paper-b-swarm        # optional: start from this preset
    name: my-experiment
    learner: {gamma: 0.99}
    world:
      starts: [[1, 4], [3, 1]]
      goals: [{x: [31, 36], y: [31, 36]}]
    rewards: {swarm: true}
    experiment: {runs: 4, episodes: 500}
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import yaml

from swarm_nf_ros.errors import ConfigError

__all__ = [
    "BaselineConfig",
    "ExperimentConfig",
    "LearnerConfig",
    "Rect",
    "RewardConfig",
    "ScenarioConfig",
    "WorldConfig",
    "apply_overrides",
    "from_mapping",
    "parse_override",
    "read_yaml",
    "to_mapping",
]

ActorNormalization = Literal["firing", "weights"]
SwarmRule = Literal["printed", "transition", "shaping", "new_cell", "progress"]
Space = Literal["grid", "continuous"]
ActionMode = Literal["discrete", "combined"]
Coefficients = Literal["positive", "net"]
CrashCritic = Literal["learn", "skip", "skip-unchanged-input"]
HeatRules = Literal["all", "actor"]
ActorUpdate = Literal["printed", "policy_gradient"]
Inputs = Literal["position", "position+neighbour"]
NeighbourRules = Literal[
    "product", "additive", "additive-actor", "product+position", "position-critic",
    "product+position-critic",
]
_ARRANGEMENTS: dict[str, tuple[bool, tuple[tuple[bool, bool], ...]]] = {
    "additive": (False, ((True, True), (True, True))),
    "additive-actor": (False, ((True, True), (False, True))),
    "product+position": (True, ((True, True), (True, True))),
    "position-critic": (True, ((True, False), (False, True))),
    "product+position-critic": (True, ((True, False), (True, True))),
}
"""The additive ``neighbour_rules``: whether the second group spans the whole input (else the
offset alone; the first is the position), and each group's (critic, actor) roles."""
BaselineAlgorithm = Literal["qlearning", "sarsa"]
Segment = tuple[tuple[float, float], tuple[float, float]]
MAX_ARENA_SIDE = 1000
"""The widest and highest arena: the world keeps maps of every cell (a 1000 x 1000 arena's take
a few MiB; a continuous one's goal distance at a quarter of a unit, 128 MiB)."""
MAX_AGENTS = 1000
"""The most starts (agents) a scenario may have; ``swarm-nf run`` starts fewer (its own
limit, swarm_nf_ros.ros.launch.MAX_AGENTS)."""


def _require(condition: bool, name: str, message: str, value: object) -> None:
    if not condition:
        raise ConfigError(f"{name}: {message}, got {value!r}")


def _finite(name: str, value: float) -> None:
    _require(math.isfinite(value), name, "must be a finite number", value)


def _on_segment(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether point p lies on the closed segment a-b (a start on a wall)."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    qx, qy = a[0] - p[0], a[1] - p[1]
    if qx * ey - qy * ex != 0.0:
        return False
    ee = ex * ex + ey * ey
    if ee == 0.0:
        return (qx, qy) == (0.0, 0.0)
    s = -(qx * ex + qy * ey) / ee
    return 0.0 <= s <= 1.0


@dataclass(frozen=True)
class LearnerConfig:
    """Each agent's fuzzy net and actor-critic (Table I)."""

    sigma: float = 0.1
    """Standard deviation of every Gaussian membership function, Eq. 1 (fixed, not learned)."""
    threshold: float = 0.4
    """F of Eq. 3: a new membership function is made when max_s B_{i,s}(x_i) < F."""
    v_init: float = 1.0
    """Initial critic weight v_k of a new rule."""
    w_init: float = 0.25
    """Initial actor weight w_kj of a new rule, for every action j."""
    beta_v: float = 0.3
    """Critic learning rate, Eq. 11."""
    beta_w: float = 0.3
    """Actor learning rate, Eq. 12."""
    gamma: float = 0.9
    """Discount of the TD error, Eq. 10."""
    temperature: float = 0.1
    """T of the Boltzmann policy, Eq. 6."""
    n_actions: int = 4
    """m: the number of discrete actions (up, down, left, right)."""
    actor_normalization: ActorNormalization = "firing"
    """Denominator of Eq. 5: ``firing`` divides by sum_k phi_k (as Eq. 4 does), ``weights``
    by sum_k w_kj as printed. See docs/departures.md."""
    actor_bound: float | None = None
    """Bounded preferences: with a value b, Eq. 12 keeps every actor weight w_kj in [-b, b], so
    the Boltzmann policy (Eq. 6) keeps every action's probability above exp(-2b / T) relative to
    the best. None (the paper): unbounded."""
    actor_update: ActorUpdate = "printed"
    """Eq. 12's step for the action taken: ``printed`` beta_w * TD * phi_k;
    ``policy_gradient`` that times (1 - P(a_t | x_t)), the taken action's part of the gradient of
    log P (Eq. 6): an action already near-certain stops gaining weight, so a preference learned
    early can still be overturned. See docs/departures.md."""
    actions: ActionMode = "discrete"
    """``discrete``: one of the m = 4 moves (Section 3.1). ``combined``: a move in any direction,
    the linear combination of the two dominant orthogonal directions (Eq. 7-9, Section 3.2);
    needs ``world.space: continuous``."""
    coefficients: Coefficients = "positive"
    """Eq. 8's k_i for a combined move: ``positive`` max(A_i, 0); ``net`` max(A_i - A_i', 0)
    with a_i' the direction opposite a_i, the net preference along a_i's axis, which keeps
    its meaning when every A_j is negative (a primary drawn against its axis moves alone).
    See docs/departures.md."""
    crash_critic: CrashCritic = "learn"
    """A step the world reports as a crash (the agent stays where it was, Table II's r_o; the
    ``crashed`` argument of ``update``): ``learn`` (the paper) updates the critic and the actor
    with its TD error; ``skip`` only the actor (Eq. 12), so that the crash penalty is the move's
    and does not spread through the membership functions into the values of every state near
    the wall. ``skip-unchanged-input`` is the earlier rule, kept so that its results stay
    reproducible: it skips the critic when the whole input is unchanged, which with the
    partner's offset as input misses a crash while the partner moves. See docs/departures.md
    (departure 20)."""
    inputs: Inputs = "position"
    """The learner's input x: ``position`` (the paper) its own (x, y); ``position+neighbour``
    also the offset (dx, dy) to its nearest other agent, clipped to +-``neighbour_clip``
    (swarm_nf_ros.core.observation)."""
    neighbour_clip: float = 3.0
    """Half-width of the neighbour offset's range; farther neighbours are seen at the edge."""
    neighbour_sigma: float | None = None
    """Width of the membership functions on the neighbour offset's two dimensions; None: sigma.
    A wider one makes few functions there (Eq. 3 spaces them by sigma sqrt(-2 ln F)), so the
    rules, the product over dimensions, grow by a small factor instead of hundreds. See
    docs/departures.md."""
    neighbour_rules: NeighbourRules = "product"
    """How the neighbour offset enters the rules (departure 23). ``product`` (the paper's Eq. 2
    over all four dimensions): every rule is a position cell times an offset cell. The others
    make the net groups of rules, each the product over its own dimensions, whose V and A_j add
    (Eq. 4, 5 within each group, normalised over its rules) and whose weights learn from the one
    TD error (Eq. 10-12):

    * ``additive``: rules over (x, y) and rules over (dx, dy), both in the critic and the actor;
    * ``additive-actor``: the same, the offset's rules in the actor only;
    * ``product+position``: the product rules and rules over (x, y) alone beside them, both in
      the critic and the actor;
    * ``position-critic``: the same groups, the critic on the position's, the actor on the
      product's;
    * ``product+position-critic``: the critic on both, the actor on the product's alone.

    All but ``product`` need ``inputs: position+neighbour`` and ``actor_normalization: firing``.
    """
    epsilon: float = 0.0
    """Exploration floor: the direction is drawn from (1 - epsilon) P_j + epsilon / m, P_j of
    Eq. 6, so no direction's probability falls below epsilon / m however the preferences go.
    0 (the paper): Eq. 6 alone. See docs/departures.md."""
    repeat_heat: float = 0.0
    """Exploration that grows with repetition: within a trial, Eq. 6 at x uses the temperature
    T (1 + repeat_heat * n(x)), n(x) = sum_k phi_k(x) c_k / sum_k phi_k, where c_k is rule k's
    fitness summed over the trial's earlier decisions. A state first met in a trial keeps T; a
    state the agent keeps coming back to (a loop, a crash against a wall) heats up until another
    direction is tried. 0 (the paper): T everywhere. See docs/departures.md."""
    heat_rules: HeatRules = "all"
    """Which rules n(x) of ``repeat_heat`` counts in a net of several rule groups: ``all``
    every firing rule; ``actor`` only the groups that carry the actor, so that a critic-only
    group (over the position alone, say) does not heat a place revisited at another offset.
    One-group nets are the same under both."""

    def __post_init__(self) -> None:
        for name in ("sigma", "threshold", "v_init", "w_init", "beta_v", "beta_w", "gamma"):
            _finite(name, getattr(self, name))
        _require(self.sigma > 0, "sigma", "must be > 0", self.sigma)
        _require(0 < self.threshold < 1, "threshold", "must be in (0, 1)", self.threshold)
        _require(self.beta_v >= 0, "beta_v", "must be >= 0", self.beta_v)
        _require(self.beta_w >= 0, "beta_w", "must be >= 0", self.beta_w)
        _require(0 <= self.gamma <= 1, "gamma", "must be in [0, 1]", self.gamma)
        _require(
            math.isfinite(self.temperature) and self.temperature > 0,
            "temperature",
            "must be a finite number > 0",
            self.temperature,
        )
        _require(self.n_actions == 4, "n_actions", "must be 4 (up, down, left, right)", self.n_actions)
        _require(
            self.actor_normalization in get_args(ActorNormalization),
            "actor_normalization",
            f"must be one of {list(get_args(ActorNormalization))}",
            self.actor_normalization,
        )
        if self.actor_bound is not None:
            _require(
                math.isfinite(self.actor_bound) and self.actor_bound > 0, "actor_bound",
                "must be a finite number > 0 or null", self.actor_bound,
            )
        _require(
            self.actor_update in get_args(ActorUpdate), "actor_update",
            f"must be one of {list(get_args(ActorUpdate))}", self.actor_update,
        )
        _require(
            self.inputs in get_args(Inputs), "inputs",
            f"must be one of {list(get_args(Inputs))}", self.inputs,
        )
        _require(
            math.isfinite(self.neighbour_clip) and self.neighbour_clip > 0, "neighbour_clip",
            "must be a finite number > 0", self.neighbour_clip,
        )
        _require(
            self.neighbour_rules in get_args(NeighbourRules), "neighbour_rules",
            f"must be one of {list(get_args(NeighbourRules))}", self.neighbour_rules,
        )
        if self.neighbour_rules != "product":
            _require(
                self.inputs == "position+neighbour", "neighbour_rules",
                "needs inputs: position+neighbour (with the position alone, use product)",
                self.neighbour_rules,
            )
            _require(
                self.actor_normalization == "firing", "neighbour_rules",
                "needs actor_normalization: firing", self.neighbour_rules,
            )
        if self.neighbour_sigma is not None:
            _require(
                math.isfinite(self.neighbour_sigma) and self.neighbour_sigma > 0,
                "neighbour_sigma", "must be a finite number > 0 or null", self.neighbour_sigma,
            )
        _require(
            math.isfinite(self.epsilon) and 0.0 <= self.epsilon < 1.0, "epsilon",
            "must be a number in [0, 1)", self.epsilon,
        )
        _require(
            math.isfinite(self.repeat_heat) and self.repeat_heat >= 0.0, "repeat_heat",
            "must be a finite number >= 0", self.repeat_heat,
        )
        _require(
            self.heat_rules in get_args(HeatRules), "heat_rules",
            f"must be one of {list(get_args(HeatRules))}", self.heat_rules,
        )
        _require(
            self.crash_critic in get_args(CrashCritic), "crash_critic",
            f"must be one of {list(get_args(CrashCritic))}", self.crash_critic,
        )
        _require(
            self.coefficients in get_args(Coefficients), "coefficients",
            f"must be one of {list(get_args(Coefficients))}", self.coefficients,
        )
        _require(
            self.actions in get_args(ActionMode), "actions",
            f"must be one of {list(get_args(ActionMode))}", self.actions,
        )

    def input_sigmas(self, n_inputs: int) -> tuple[float, ...]:
        """The membership functions' width in each of ``n_inputs`` input dimensions: sigma,
        and ``neighbour_sigma`` on the neighbour offset's dimensions when it is set."""
        if self.inputs == "position+neighbour" and self.neighbour_sigma is not None:
            return tuple(self.sigma if d < 2 else self.neighbour_sigma for d in range(n_inputs))
        return (self.sigma,) * n_inputs

    def input_groups(self, n_inputs: int) -> tuple[tuple[int, int], ...]:
        """The rule groups of the fuzzy net, as (start, end) ranges of input dimensions: one
        group of all (the paper's product), or with an additive ``neighbour_rules`` the
        position's and the offset's (or the whole input's)."""
        if self.neighbour_rules == "product" or n_inputs <= 2:
            return ((0, n_inputs),)
        whole, _ = _ARRANGEMENTS[self.neighbour_rules]
        return ((0, 2), (0 if whole else 2, n_inputs))

    def rule_roles(self, n_inputs: int) -> tuple[tuple[bool, bool], ...]:
        """For each group of :meth:`input_groups`, whether its rules carry the critic (Eq. 4, 11)
        and the actor (Eq. 5, 12)."""
        if len(self.input_groups(n_inputs)) == 1:
            return ((True, True),)
        return _ARRANGEMENTS[self.neighbour_rules][1]


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle of cells, bounds inclusive."""

    x: tuple[float, float]
    y: tuple[float, float]

    def __post_init__(self) -> None:
        for axis in ("x", "y"):
            lo, hi = getattr(self, axis)
            _finite(axis, lo)
            _finite(axis, hi)
            _require(lo <= hi, axis, "must be [min, max] with min <= max", [lo, hi])

    def contains(self, px: float, py: float) -> bool:
        return self.x[0] <= px <= self.x[1] and self.y[0] <= py <= self.y[1]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max)."""
        return (self.x[0], self.x[1], self.y[0], self.y[1])


@dataclass(frozen=True)
class WorldConfig:
    """The arena: the grid of Section 3.1 or the continuous square of Section 3.2.

    ``grid``: cells 1..width by 1..height, walls on four sides, moves of one cell.
    ``continuous``: the closed square [0, width] x [0, height], moves of ``step_length`` in any
    direction, internal walls as ``obstacles`` (rectangles) and ``walls`` (segments).
    """

    width: int = 36
    height: int = 36
    starts: tuple[tuple[float, float], ...] = ((1.0, 1.0),)
    """One start per agent; the number of starts is the number of agents."""
    goals: tuple[Rect, ...] = (Rect(x=(36.0, 36.0), y=(36.0, 36.0)),)
    """Goal areas; an agent arrives when its cell lies in any of them (on the grid) or when its
    move enters one (continuous)."""
    max_steps: int = 10_000
    """Episode cap: an episode not finished after this many steps is cut and counted as capped."""
    space: Space = "grid"
    """``grid`` (Section 3.1) or ``continuous`` (Section 3.2)."""
    obstacles: tuple[Rect, ...] = ()
    """Continuous only: closed rectangles no move may touch (a zero-width one is a thin wall)."""
    walls: tuple[Segment, ...] = ()
    """Continuous only: wall segments [[x1, y1], [x2, y2]] no move may touch or cross."""
    step_length: float = 1.0
    """Continuous only: how far one move goes."""
    agent_radius: float = 0.25
    """Continuous only: two agents crash when their centres come closer than twice this at any
    moment of a step (both move at once, in straight lines)."""

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            _require(2 <= getattr(self, name) <= MAX_ARENA_SIDE, name,
                     f"must be an integer in 2..{MAX_ARENA_SIDE}", getattr(self, name))
        _require(len(self.starts) >= 1, "starts", "must name at least one agent", self.starts)
        if len(self.starts) > MAX_AGENTS:
            raise ConfigError(f"starts: {len(self.starts)} agents; a scenario has at most "
                              f"{MAX_AGENTS}")
        _require(len(self.goals) >= 1, "goals", "must name at least one goal area", self.goals)
        _require(self.max_steps >= 1, "max_steps", "must be >= 1", self.max_steps)
        _require(
            self.space in get_args(Space), "space", f"must be one of {list(get_args(Space))}",
            self.space,
        )
        for name in ("step_length", "agent_radius"):
            _finite(name, getattr(self, name))
        _require(self.step_length > 0, "step_length", "must be > 0", self.step_length)
        _require(self.agent_radius >= 0, "agent_radius", "must be >= 0", self.agent_radius)
        if self.space == "grid":
            _require(not self.obstacles, "obstacles", "need space: continuous", self.obstacles)
            _require(not self.walls, "walls", "need space: continuous", self.walls)
        for i, ((ax, ay), (bx, by)) in enumerate(self.walls):
            for v in (ax, ay, bx, by):
                _finite(f"walls[{i}]", v)
        seen: list[tuple[float, float]] = []
        for i, (x, y) in enumerate(self.starts):
            where = f"starts[{i}]"
            _finite(where, x)
            _finite(where, y)
            if self.space == "grid":
                _require(
                    float(x).is_integer() and float(y).is_integer(),
                    where,
                    "must be whole cell coordinates",
                    [x, y],
                )
                _require(
                    1 <= x <= self.width and 1 <= y <= self.height,
                    where,
                    f"must lie inside the arena 1..{self.width} x 1..{self.height}",
                    [x, y],
                )
                _require((x, y) not in seen, where, "must differ from the other starts", [x, y])
            else:
                _require(
                    0 <= x <= self.width and 0 <= y <= self.height,
                    where,
                    f"must lie inside the arena [0, {self.width}] x [0, {self.height}]",
                    [x, y],
                )
                for j, (ox, oy) in enumerate(seen):
                    _require(
                        math.hypot(x - ox, y - oy) >= 2 * self.agent_radius, where,
                        f"is closer than 2 * agent_radius to starts[{j}]", [x, y],
                    )
                for k, ob in enumerate(self.obstacles):
                    _require(not ob.contains(x, y), where, f"lies in obstacles[{k}]", [x, y])
                for k, (a, b) in enumerate(self.walls):
                    _require(
                        not _on_segment((x, y), a, b), where,
                        f"lies on walls[{k}]", [x, y],
                    )
            _require(
                not any(g.contains(x, y) for g in self.goals), where, "lies in a goal area", [x, y]
            )
            seen.append((x, y))

    @property
    def n_agents(self) -> int:
        return len(self.starts)


@dataclass(frozen=True)
class RewardConfig:
    """Rewards of Table I; the swarm terms are Eq. 13-15."""

    goal: float = 100.0
    """r_goal, given on the step an agent enters a goal area."""
    crash: float = -1.0
    """r_o, given to an agent whose move hit a wall or another agent (it stays where it was)."""
    swarm: bool = False
    """Add the swarm term of Eq. 15 (swarm learning); off is individual learning."""
    r_swarm: float = 1.0
    """Added when min_dis <= D <= max_dis, Eq. 14."""
    r_a_swarm: float = -1.0
    """Added otherwise."""
    a_swarm_distance: bool = False
    """Table II: out of band the agent gets ``r_a_swarm`` times its distance D to its nearest
    neighbour (with r_a_swarm = -1, Table II's "-dis") instead of ``r_a_swarm``."""
    corner: float | None = None
    """r_c of Table II, for a crash into a corner (continuous arena: the move's x part alone and
    its y part alone would each crash). None: corners cost ``crash`` like any wall."""
    min_dis: float = 1.5
    max_dis: float = 3.0
    swarm_rule: SwarmRule = "printed"
    """How the swarm term is handed out (only with ``swarm: true``; see
    docs/swarm_rewards.md):

    * ``printed``: Eq. 15 as printed, +r_swarm on every step in band, r_a-swarm on every step
      out of band. At gamma 0.9 hovering in band is worth ~10, the goal 57 steps away 0.25.
    * ``transition``: the reward goes to the move that changes the formation, as Section 3.1
      words it ("the action which caused swarm states was encouraged"): +r_swarm on the step
      an agent's nearest neighbour comes into band, r_a-swarm on the step it leaves the band,
      0 while staying in or staying out.
    * ``shaping``: potential-based shaping F = gamma * Phi(s') - Phi(s) with Phi = r_swarm in
      band, r_a-swarm out of band and 0 once the agent arrived or travels alone (Ng et al.
      1999); gamma is ``shaping_gamma``, or the learner's gamma when that is unset.
    * ``new_cell``: Eq. 15's +r_swarm / r_a-swarm, but only on a step into a cell the agent has
      not been in during this episode, so hovering or looping collects nothing.
    * ``progress``: Eq. 15's +r_swarm / r_a-swarm, but only on a step that brings the agent
      nearer the goal than it has been in this episode (distance along the free space:
      swarm_nf_ros.world.distance), so the swarm term is paid at most once per stretch of route
      and never for wandering, in open space or in a maze."""
    shaping_gamma: float | None = None
    """gamma of ``swarm_rule: shaping``; None (the default) takes ``learner.gamma``."""

    def __post_init__(self) -> None:
        for name in ("goal", "crash", "r_swarm", "r_a_swarm", "min_dis", "max_dis"):
            _finite(name, getattr(self, name))
        _require(
            self.swarm_rule in get_args(SwarmRule),
            "swarm_rule",
            f"must be one of {list(get_args(SwarmRule))}",
            self.swarm_rule,
        )
        if self.corner is not None:
            _finite("corner", self.corner)
        if self.shaping_gamma is not None:
            _finite("shaping_gamma", self.shaping_gamma)
            _require(
                0 <= self.shaping_gamma <= 1, "shaping_gamma", "must be in [0, 1]",
                self.shaping_gamma,
            )
        _require(self.min_dis >= 0, "min_dis", "must be >= 0", self.min_dis)
        _require(
            self.max_dis >= self.min_dis, "max_dis", "must be >= min_dis", self.max_dis
        )


@dataclass(frozen=True)
class ExperimentConfig:
    """How many runs of how many episodes, and from which seed."""

    runs: int = 10
    """Independent runs (the paper averages 10)."""
    episodes: int = 2000
    """Episodes (the paper's trials) per run."""
    seed: int = 0
    """Seed of run 0; run r uses seed + r, and every RNG of a run is spawned from its seed."""
    learning: bool = True
    """False evaluates loaded learners without changing them."""
    greedy: bool = False
    """Select actions by argmax instead of Eq. 6 during the episodes (evaluation)."""
    route_episodes: tuple[int, ...] = (1, 300)
    """Episodes (1-based) whose routes are recorded and drawn; the last is always added."""
    pretrain: str | None = None
    """A scenario whose trained learners this one starts from (paper-d starts from
    paper-b-swarm); it is trained first, with the same runs and seeds, into ``pretrain/``."""
    pretrain_episodes: int | None = None
    """Episodes of the pretraining; default: the pretrain scenario's own."""
    init_from: str | None = None
    """A folder of saved learners (``run_<r>/agent_<i>.npz``, as ``train --out`` writes under
    ``learners/``) to start from instead of fresh ones or a pretraining."""

    def __post_init__(self) -> None:
        _require(self.runs >= 1, "runs", "must be >= 1", self.runs)
        _require(self.episodes >= 1, "episodes", "must be >= 1", self.episodes)
        _require(self.seed >= 0, "seed", "must be >= 0", self.seed)
        if self.pretrain_episodes is not None:
            _require(
                self.pretrain_episodes >= 1, "pretrain_episodes", "must be >= 1",
                self.pretrain_episodes,
            )
        for e in self.route_episodes:
            _require(e >= 1, "route_episodes", "must hold episode numbers >= 1", e)


@dataclass(frozen=True)
class BaselineConfig:
    """A tabular baseline over the grid cells (swarm_nf_ros.baselines). Exploration and
    discount are the scenario's: Boltzmann at ``learner.temperature`` (Eq. 6's T) and
    ``learner.gamma``. The screen of alpha and Q init per preset, and the values chosen, are in
    docs/baselines.md."""

    algorithm: BaselineAlgorithm = "qlearning"
    """``qlearning``: Watkins' one-step Q-learning; ``sarsa``: SARSA(lambda) with replacing
    traces."""
    alpha: float = 0.5
    """The learning rate of the table's update."""
    trace_decay: float = 0.9
    """lambda of SARSA(lambda) (unused by Q-learning)."""
    q_init: float | None = None
    """Every Q(s, a) at the start; None takes ``learner.v_init``, the fuzzy critic's start."""

    def __post_init__(self) -> None:
        _require(
            self.algorithm in get_args(BaselineAlgorithm), "algorithm",
            f"must be one of {list(get_args(BaselineAlgorithm))}", self.algorithm,
        )
        _require(math.isfinite(self.alpha) and 0 < self.alpha <= 1, "alpha",
                 "must be a number in (0, 1]", self.alpha)
        _require(math.isfinite(self.trace_decay) and 0 <= self.trace_decay <= 1, "trace_decay",
                 "must be a number in [0, 1]", self.trace_decay)
        if self.q_init is not None:
            _finite("q_init", self.q_init)


@dataclass(frozen=True)
class ScenarioConfig:
    """A whole experiment: what the headless runner and the ROS nodes both read."""

    name: str
    description: str = ""
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    rewards: RewardConfig = field(default_factory=RewardConfig)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)

    def __post_init__(self) -> None:
        _require(bool(self.name.strip()), "name", "must not be empty", self.name)
        if self.rewards.swarm and self.world.n_agents < 2:
            raise ConfigError("rewards.swarm: swarm rewards need at least two agents in starts")
        if self.learner.actions == "combined" and self.world.space != "continuous":
            raise ConfigError("learner.actions: combined moves need world.space: continuous")


# --- mapping <-> dataclass ----------------------------------------------------------------

T = TypeVar("T")


def to_mapping(obj: Any) -> Any:
    """A dataclass as plain YAML/JSON data (tuples become lists)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_mapping(v) for v in obj]
    return obj


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _coerce(tp: Any, value: Any, where: str) -> Any:
    origin = get_origin(tp)
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError(f"{where}: must be one of {list(get_args(tp))}, got {value!r}")
        return value
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _coerce(inner, value, where)
    if origin is tuple:
        args = get_args(tp)
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise ConfigError(f"{where}: must be a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: must be a list of {len(args)} values, got {value!r}")
        return tuple(_coerce(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if dataclasses.is_dataclass(tp):
        return from_mapping(typing.cast(type[Any], tp), value, where)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: must be an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: must be a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: must be a string, got {value!r}")
        return value
    raise ConfigError(f"{where}: unsupported type {_type_name(tp)}")  # pragma: no cover


def from_mapping(cls: type[T], data: Any, where: str = "") -> T:
    """Build dataclass ``cls`` from ``data``, naming ``where`` in every error."""
    prefix = f"{where}." if where else ""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where or cls.__name__}: must be a mapping, got {data!r}")
    hints = get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(typing.cast(Any, cls))}
    unknown = sorted(str(k) for k in data if k not in names)
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown key (known: {', '.join(sorted(names))})")
    kwargs = {k: _coerce(hints[k], v, f"{prefix}{k}") for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{prefix}{exc}") from None
    except TypeError as exc:
        raise ConfigError(f"{where or cls.__name__}: {exc}") from None


def _merge(base: dict[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def parse_override(text: str) -> dict[str, Any]:
    """``learner.gamma=0.99`` as the nested mapping ``{"learner": {"gamma": 0.99}}``."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"override {text!r}: must look like section.key=value")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        raise ConfigError(f"override {text!r}: value is not valid YAML") from None
    nested: dict[str, Any] = {}
    cursor = nested
    parts = key.strip().split(".")
    for part in parts[:-1]:
        cursor = cursor.setdefault(part, {})
    cursor[parts[-1]] = value
    return nested


def apply_overrides(
    scenario: ScenarioConfig, overrides: Sequence[Mapping[str, Any]]
) -> ScenarioConfig:
    """A new scenario with nested mappings merged over it and every field validated again."""
    data: dict[str, Any] = to_mapping(scenario)
    for update in overrides:
        data = _merge(data, update)
    return from_mapping(ScenarioConfig, data)


def read_yaml(path: str | Path) -> dict[str, Any]:
    """The mapping of sections in a scenario file (see :func:`swarm_nf_ros.scenarios.load_yaml`,
    which resolves its ``scenario:`` key); every error names the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{at}") from None
    if data is None:
        raise ConfigError(f"{path}: file is empty")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: must be a mapping of sections, got {type(data).__name__}")
    return dict(data)
