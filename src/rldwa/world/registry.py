"""The scenario catalogue: packaged YAML scenarios and procedural generators, by name.

Each entry of the registry is a factory ``(seed, unknown_is_obstacle) -> Scenario``, as IR-SIM
keeps its world makers: the four paper scenarios (``world/scenarios/*.yaml``) are registered
from the package's files, and ``random`` (:func:`rldwa.world.apartment.random_apartment`) is one
more entry, seeded. :func:`load_scenario` resolves a name, or else a path to a scenario file;
:func:`register_scenario` adds an entry (a plug-in world, a test fixture).
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from rldwa.atomic import atomic_write_text
from rldwa.config import suggest
from rldwa.errors import RldwaError, ScenarioError
from rldwa.safeio import MAX_YAML_BYTES, load_yaml, read_text
from rldwa.world.apartment import random_apartment
from rldwa.world.home import add_home_life
from rldwa.world.scenario import Scenario
from rldwa.world.schema import scenario_from_dict, scenario_to_dict

RANDOM = "random"
"""Name of the procedural scenario (:func:`rldwa.world.apartment.random_apartment`, with
:func:`rldwa.world.home.add_home_life`)."""
HOME_LIFE_TAG = 0x4F3E
"""Second seed word of the ``random`` scenario's turn-backs and walkers."""

Factory = Callable[[int | None, bool | None], Scenario]
"""``factory(seed, unknown_is_obstacle) -> Scenario`` (``None``: the entry's own default)."""


class Entry(NamedTuple):
    """One registered scenario.

    Attributes
    ----------
    factory : callable
        ``(seed, unknown_is_obstacle) -> Scenario``.
    seeded : bool
        Whether the seed changes the scenario (a generator) or is ignored (a fixed world).
    packaged : bool
        Shipped as a YAML file of the package (listed by :func:`list_scenarios`).
    """

    factory: Factory
    seeded: bool = False
    packaged: bool = False


_REGISTRY: dict[str, Entry] = {}


def register_scenario(name: str, factory: Factory, *, seeded: bool = False,
                      packaged: bool = False) -> None:
    """Add (or replace) the catalogue entry ``name``."""
    _REGISTRY[name] = Entry(factory, seeded, packaged)


def _packaged() -> Any:
    return resources.files("rldwa.world").joinpath("scenarios")


def _parse_yaml(text: str, source: str | Path) -> Any:
    """Bounded YAML (:func:`rldwa.safeio.load_yaml`: alias expansion limited)."""
    try:
        return load_yaml(text, source)
    except RldwaError as exc:
        raise ScenarioError(str(exc)) from None


def _packaged_factory(fname: str) -> Factory:
    def load(seed: int | None, unknown_is_obstacle: bool | None) -> Scenario:
        text = _packaged().joinpath(fname).read_text()
        return scenario_from_dict(_parse_yaml(text, fname), None, fname, unknown_is_obstacle)

    return load


def _random(seed: int | None, unknown_is_obstacle: bool | None) -> Scenario:
    scenario = random_apartment(np.random.default_rng(seed), seed=seed)
    # turn-backs and 0-2 other walkers, from their own stream (the same apartment as without)
    home_seed = None if seed is None else [int(seed), HOME_LIFE_TAG]
    scenario = add_home_life(scenario, np.random.default_rng(home_seed))
    if unknown_is_obstacle is not None:
        scenario.grid.unknown_is_obstacle = bool(unknown_is_obstacle)
    return scenario


for _file in sorted(p.name for p in _packaged().iterdir() if p.name.endswith(".yaml")):
    register_scenario(_file[: -len(".yaml")], _packaged_factory(_file), packaged=True)
register_scenario(RANDOM, _random, seeded=True)


def list_scenarios() -> list[str]:
    """Names of the packaged scenarios (the paper's four and the home ``h*`` ones), sorted;
    ``random`` is not listed."""
    return sorted(name for name, e in _REGISTRY.items() if e.packaged)


def scenario_names() -> list[str]:
    """Every registered name: the packaged scenarios, then the others (``random``, ...)."""
    return [*list_scenarios(), *(n for n, e in _REGISTRY.items() if not e.packaged)]


def is_seeded(name: str) -> bool:
    """Whether the registered scenario ``name`` is drawn from its seed (False for files)."""
    entry = _REGISTRY.get(name)
    return entry is not None and entry.seeded


def load_scenario(
    name_or_path: str | Path,
    seed: int | None = None,
    unknown_is_obstacle: bool | None = None,
) -> Scenario:
    """Load a scenario by registered name (:func:`scenario_names`) or a YAML file path.

    Parameters
    ----------
    name_or_path : str or Path
        A registered name (``s1-u-path``, ..., ``random``: a procedural apartment drawn from
        ``seed``), or a path to a scenario YAML file.
    seed : int, optional
        Seed of a generated scenario (same seed, same apartment); ignored otherwise. None
        draws fresh entropy.
    unknown_is_obstacle : bool, optional
        Overrides the file's ``unknown_is_obstacle``.

    Raises
    ------
    ScenarioError
        Unknown name (the message lists the valid ones), missing or malformed file.
    """
    if isinstance(name_or_path, str) and name_or_path in _REGISTRY:
        return _REGISTRY[name_or_path].factory(seed, unknown_is_obstacle)
    path = Path(name_or_path)
    looks_like_file = path.suffix.lower() in (".yaml", ".yml") or len(path.parts) > 1
    if not path.exists():
        if looks_like_file:
            raise ScenarioError(f"scenario file not found: {path}")
        valid = scenario_names()
        raise ScenarioError(f"unknown scenario {str(name_or_path)!r}"
                            f"{suggest(str(name_or_path), valid)}; valid names: "
                            f"{', '.join(valid)}, or a path to a scenario YAML file")
    try:
        text = read_text(path, MAX_YAML_BYTES, "scenario file")  # regular files only, bounded
    except RldwaError as exc:
        raise ScenarioError(str(exc)) from None
    return scenario_from_dict(_parse_yaml(text, path), path.parent, path, unknown_is_obstacle)


def save_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write ``scenario`` as a YAML file plus its map as a map_server YAML + PGM beside it.

    The map is saved as ``<stem>_map.yaml`` / ``.pgm`` in the same folder and referenced by a
    relative path, so :func:`load_scenario` on the result gives the same grid, route and start.
    Every file is written to a temporary and renamed. Returns the scenario path.
    """
    path = Path(path)
    map_path = scenario.grid.to_yaml(path.with_name(f"{path.stem}_map.yaml"))
    text = yaml.safe_dump(scenario_to_dict(scenario, map_path.name), sort_keys=False)
    return atomic_write_text(path, text)
