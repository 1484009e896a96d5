"""A sweep's SPEC file: scenarios x named variants x seeds, and the control of each variant.

Every cell (scenario, variant, seed) resolves to the scenario ``swarm-nf train --runs 1 --seed
S`` runs for it (:func:`swarm_nf_ros.scenarios.resolve`). docs/sweeps.md describes the format.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_nf_ros.config import ScenarioConfig, read_yaml
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.scenarios import SCENARIOS, resolve
from swarm_nf_ros.sweep.criteria import FIGURE_NAMES, FIGURES

__all__ = ["Cell", "Row", "SpecError", "SweepSpec", "load_spec", "parse_spec"]

_KEYS = ("name", "scenarios", "variants", "control", "seeds", "episodes", "block", "figures")
_VARIANT_KEYS = ("scenario", "set")


class SpecError(ConfigError):
    """A SPEC file that cannot be read or does not describe a sweep."""


@dataclass(frozen=True)
class Row:
    """One variant on one scenario: a row of the report's tables."""

    scenario: str
    """A preset name or a scenario file, as the SPEC gives it."""
    variant: str
    overrides: tuple[str, ...]
    label: str
    """The row's name in the report: the variant, or ``variant (scenario)`` when the variant
    runs on several scenarios."""


@dataclass(frozen=True)
class Cell:
    row: Row
    seed: int
    config: ScenarioConfig
    """What ``swarm-nf train --runs 1 --seed <seed>`` runs for the row."""

    @property
    def name(self) -> str:
        return f"{self.row.label} seed {self.seed}"


@dataclass(frozen=True)
class SweepSpec:
    name: str
    path: Path
    rows: tuple[Row, ...]
    controls: tuple[tuple[Row, Row], ...]
    """(variant's row, its control's row), in the SPEC's order."""
    seed_groups: tuple[tuple[int, ...], ...]
    """The seeds, in groups: each group has its own comparison table."""
    episodes: int | None
    block: int | None
    """Runs per row of the criteria table (None: the whole group)."""
    figures: tuple[str, ...]
    """The criteria tested against the control (:data:`FIGURE_NAMES`)."""
    cells: tuple[Cell, ...]

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(s for group in self.seed_groups for s in group)


def load_spec(path: str | Path) -> SweepSpec:
    """The SPEC at ``path``; every error is a :class:`SpecError` naming the file and field."""
    path = Path(path)
    try:
        data = read_yaml(path)
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not a text file") from None
    except ConfigError as exc:
        raise SpecError(str(exc)) from None
    try:
        return parse_spec(data, path)
    except ConfigError as exc:
        raise SpecError(f"{path}: {exc}") from None


def parse_spec(data: Any, path: Path) -> SweepSpec:
    """A SPEC's mapping; scenario files are relative to ``path``'s folder."""
    if data is None:
        raise ConfigError("file is empty")
    if not isinstance(data, Mapping):
        raise ConfigError(f"must be a mapping (scenarios, variants, seeds...), got "
                          f"{type(data).__name__}")
    unknown = sorted(str(k) for k in data if k not in _KEYS)
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown key (known: {', '.join(_KEYS)})")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name.strip() or "/" in name:
        raise ConfigError(f"name: must be a non-empty name without '/', got {name!r}")
    scenarios = _scenarios(data.get("scenarios"), path.parent)
    episodes = _positive_or_none(data.get("episodes"), "episodes")
    block = _positive_or_none(data.get("block"), "block")
    seed_groups = _seeds(data.get("seeds"))
    rows = _rows(data.get("variants"), scenarios, path.parent)
    controls = _controls(data.get("control"), rows)
    figures = _figures(data.get("figures"))
    cells = tuple(
        Cell(row, seed, _resolve(row, episodes, seed))
        for row in rows for seed in (s for group in seed_groups for s in group)
    )
    return SweepSpec(name=name, path=path, rows=rows, controls=controls,
                     seed_groups=seed_groups, episodes=episodes, block=block, figures=figures,
                     cells=cells)


def _positive_or_none(value: Any, key: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"{key}: must be an integer >= 1, got {value!r}")
    return value


def _scenario_source(text: Any, where: str, folder: Path) -> str:
    """A preset name, or a scenario file's path (relative to the SPEC's folder)."""
    if not isinstance(text, str) or not text.strip():
        raise ConfigError(f"{where}: must be a preset name or a YAML path, got {text!r}")
    if text in SCENARIOS:
        return text
    file = Path(text) if Path(text).is_absolute() else folder / text
    if text.endswith((".yaml", ".yml")) or file.exists():
        if not file.is_file():
            raise ConfigError(f"{where}: {text}: no such scenario file")
        return str(file)
    raise ConfigError(f"{where}: unknown scenario {text!r} (a preset, see `swarm-nf "
                      f"scenarios`, or a .yaml file)")


def _scenarios(value: Any, folder: Path) -> tuple[str, ...]:
    if value is None:
        return ()
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items:
        raise ConfigError(f"scenarios: must be a list of presets or YAML paths, got {value!r}")
    out = tuple(_scenario_source(s, f"scenarios[{i}]", folder) for i, s in enumerate(items))
    if len(set(out)) != len(out):
        raise ConfigError("scenarios: lists a scenario twice")
    return out


def _seeds(value: Any) -> tuple[tuple[int, ...], ...]:
    """A list of seeds (one group), ``{from, count}`` (one group), or a list of those."""
    if value is None:
        raise ConfigError("seeds: missing (a list, {from: S, count: N}, or a list of those)")
    if isinstance(value, Mapping):
        groups = [_seed_range(value, "seeds")]
    elif isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
        groups = [_seed_range(v, f"seeds[{i}]") for i, v in enumerate(value)]
    elif isinstance(value, list) and value:
        for i, s in enumerate(value):
            if isinstance(s, bool) or not isinstance(s, int) or s < 0:
                raise ConfigError(f"seeds[{i}]: must be an integer >= 0, got {s!r}")
        groups = [tuple(value)]
    else:
        raise ConfigError(f"seeds: must be a list of integers, {{from: S, count: N}}, or a list "
                          f"of those, got {value!r}")
    every = [s for g in groups for s in g]
    if len(set(every)) != len(every):
        raise ConfigError("seeds: lists a seed twice")
    return tuple(groups)


def _seed_range(value: Mapping[str, Any], where: str) -> tuple[int, ...]:
    if set(value) != {"from", "count"}:
        raise ConfigError(f"{where}: must be {{from: S, count: N}}, got {dict(value)!r}")
    first, count = value["from"], value["count"]
    if isinstance(first, bool) or not isinstance(first, int) or first < 0:
        raise ConfigError(f"{where}.from: must be an integer >= 0, got {first!r}")
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ConfigError(f"{where}.count: must be an integer >= 1, got {count!r}")
    return tuple(range(first, first + count))


def _overrides(value: Any, where: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if not isinstance(value, list) or not all(isinstance(o, str) for o in value):
        raise ConfigError(f"{where}: must be a list of section.key=value overrides, got "
                          f"{value!r}")
    return tuple(value)


def _rows(value: Any, scenarios: tuple[str, ...], folder: Path) -> tuple[Row, ...]:
    if not isinstance(value, Mapping) or not value:
        raise ConfigError("variants: must map variant names to lists of overrides "
                          "(or to {scenario: ..., set: [...]})")
    found: list[tuple[str, tuple[str, ...], tuple[str, ...]]] = []
    for name, entry in value.items():
        where = f"variants.{name}"
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(f"variants: a variant's name must be a non-empty string, got "
                              f"{name!r}")
        own: tuple[str, ...] = ()
        if isinstance(entry, Mapping):
            extra = sorted(str(k) for k in entry if k not in _VARIANT_KEYS)
            if extra:
                raise ConfigError(f"{where}.{extra[0]}: unknown key (known: scenario, set)")
            overrides = _overrides(entry.get("set"), f"{where}.set")
            if "scenario" in entry:
                own = (_scenario_source(entry["scenario"], f"{where}.scenario", folder),)
        else:
            overrides = _overrides(entry, where)
        runs_on = own or scenarios
        if not runs_on:
            raise ConfigError(f"{where}: no scenario (give scenarios: [...] or the variant's "
                              f"own scenario:)")
        found.append((name, overrides, runs_on))
    several = any(len(runs_on) > 1 for _, _, runs_on in found)
    rows = []
    for name, overrides, runs_on in found:
        for scenario in runs_on:
            label = f"{name} ({_short(scenario)})" if several else name
            row = Row(scenario=scenario, variant=name, overrides=overrides, label=label)
            try:
                _resolve(row, None, 0)
            except ConfigError as exc:
                raise ConfigError(f"variants.{name}: {exc}") from None
            rows.append(row)
    return tuple(rows)


def _short(scenario: str) -> str:
    return scenario if scenario in SCENARIOS else Path(scenario).stem


def _controls(value: Any, rows: tuple[Row, ...]) -> tuple[tuple[Row, Row], ...]:
    """``control: NAME`` (every other variant against NAME) or ``{variant: NAME or [NAMEs]}``."""
    if value is None:
        return ()
    variants = list(dict.fromkeys(r.variant for r in rows))
    pairs: list[tuple[str, str]] = []
    if isinstance(value, str):
        _known(value, variants, "control")
        pairs = [(v, value) for v in variants if v != value]
    elif isinstance(value, Mapping):
        for variant, controls in value.items():
            _known(variant, variants, "control")
            names = [controls] if isinstance(controls, str) else controls
            if not isinstance(names, list) or not names:
                raise ConfigError(f"control.{variant}: must be a variant or a list of them")
            for c in names:
                _known(c, variants, f"control.{variant}")
                if c == variant:
                    raise ConfigError(f"control.{variant}: a variant is not its own control")
                pairs.append((variant, c))
    else:
        raise ConfigError(f"control: must be a variant, or map variants to their controls, "
                          f"got {value!r}")
    out = []
    for variant, control in pairs:
        control_rows = [r for r in rows if r.variant == control]
        for row in (r for r in rows if r.variant == variant):
            same = [r for r in control_rows if r.scenario == row.scenario]
            if not same and len(control_rows) > 1:
                raise ConfigError(f"control: {control} runs on several scenarios, none of "
                                  f"them {variant}'s {row.scenario}")
            out.append((row, (same or control_rows)[0]))
    return tuple(out)


def _known(name: Any, variants: Sequence[str], where: str) -> None:
    if name not in variants:
        raise ConfigError(f"{where}: {name!r} is not a variant (variants: "
                          f"{', '.join(variants)})")


def _figures(value: Any) -> tuple[str, ...]:
    if value is None:
        return FIGURE_NAMES
    if not isinstance(value, list) or not value or any(v not in FIGURES for v in value):
        raise ConfigError(f"figures: must be a list of {', '.join(FIGURES)}, got {value!r}")
    if len(set(value)) != len(value):
        raise ConfigError("figures: lists a figure twice")
    return tuple(value)


def _resolve(row: Row, episodes: int | None, seed: int) -> ScenarioConfig:
    """The scenario ``swarm-nf train --runs 1 --seed <seed>`` runs for ``row``."""
    preset = row.scenario if row.scenario in SCENARIOS else None
    scenario = resolve(preset, None if preset else row.scenario, row.overrides,
                       episodes=episodes, seed=seed, runs=1)
    if scenario.experiment.init_from is not None:
        raise ConfigError("experiment.init_from: a sweep's workers share no disk with the "
                          "driver; pretrain with experiment.pretrain instead")
    return scenario
