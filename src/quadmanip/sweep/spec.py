"""Sweep definitions: a ``[sweep]`` table in a scenario TOML (issue 10, item 2).

::

    [sweep]
    n = 20                  # random samples (with [sweep.random]; --n overrides)
    seed = 1                # seed of the random samples' Generator
    seeds = [0, 1, 2]       # Monte Carlo over the sensor noise (or a count: seeds = 3)
    [sweep.grid]            # Cartesian product, keys in file order, the last fastest
    "payload.0.mass" = [0.05, 0.1, 0.2]
    "gains.fmrlc.k_phi" = [1.0, 2.0]
    [sweep.random]          # one draw per sample, keys in file order
    "arm.b1" = { uniform = [0.0, 0.01] }
    "target.1.position" = { choice = [[20, 20, 20], [10, 10, 5]] }
    "sensors.gyro.noise_density" = { normal = [1e-4, 1e-5] }   # mean, std

Keys are dotted paths into the scenario: its own keys (``duration``, ``controller``,
``sim.step``, ``sensors.seed``, ``initial.q``, ``gains.<key>``, ...), entries of its
lists of tables and of its vectors numbered from 0 (``payload.0.mass``,
``target.1.position``, ``initial.q.2``), and the ``[params] overrides`` keys
(``arm.b1``, ``body.m``, ``rotors.1.K_F``: rotors keep their numbers 1-4), which go to
``params.overrides``.

The runs are the grid's cells x the random samples x the seeds, in that order (a
cell's samples are the same for every cell: common random numbers).  Every key,
range and distribution is checked before any run: each grid value, each ``choice``
option and both ends of each ``uniform`` range are applied to the base scenario and
validated, and every concrete run goes through :func:`quadmanip.sim.prepare`
(parameters, inverse kinematics of every target, gains).  A bad one raises a
one-line :class:`SweepError` naming the key, the value and the rule.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..sim import prepare
from ..sim.scenario import BUILTIN_SCENARIOS, Scenario, ScenarioError, _validate

__all__ = ["DISTRIBUTIONS", "PARAM_SECTIONS", "Run", "SweepError", "SweepSpec",
           "apply_values", "load_base", "load_sweep", "mission_runs", "runs_digest",
           "sweep_from_dict"]

#: First parts of a dotted key that name a ``[params] overrides`` key.
PARAM_SECTIONS: tuple[str, ...] = ("body", "rotors", "arm", "environment")
#: Distributions of ``[sweep.random]`` and what their list holds.
DISTRIBUTIONS: dict[str, str] = {"uniform": "[low, high]", "normal": "[mean, std]",
                                 "choice": "[option, ...]"}
#: Free tables of the scenario, where a sweep may create keys (checked later by the
#: controller's or the estimator's gains record).
_FREE = ("gains", "estimator_gains")
_SWEEP_KEYS = ("n", "seed", "seeds", "grid", "random")


class SweepError(InputError):
    """A bad ``[sweep]`` table; the one-line message names the key, value and rule."""


@dataclass(frozen=True)
class Run:
    """One concrete run of a sweep.

    Attributes
    ----------
    index : int
        Position in the sweep (deterministic order).
    scenario : Scenario
    values : dict
        The swept keys as written, with this run's values.
    cell : int
        The grid cell (0 without a grid).
    """

    index: int
    scenario: Scenario
    values: dict[str, Any] = field(default_factory=dict)
    cell: int = 0


def _plain(x: Any) -> Any:
    """model_dump output with tuples as lists (so entries can be assigned)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    return x


def _set(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    if not all(parts):
        raise SweepError(f"sweep key {key!r}: empty part in the dotted key")
    if parts[0] in PARAM_SECTIONS:
        data["params"]["overrides"][key] = value
        return
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = ".".join(parts[:i]) or "(top level)"
        free = i >= 1 and parts[0] in _FREE or parts[:2] == ["params", "overrides"]
        if isinstance(node, list):
            if not (part.isdigit() and int(part) < len(node)):
                raise SweepError(f"sweep key {key!r}: {where} has {len(node)} entries, "
                                 f"numbered 0-{len(node) - 1} (got {part!r})")
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
        elif isinstance(node, dict):
            if part not in node and not free:
                raise SweepError(f"sweep key {key!r}: unknown key {part!r} in {where} "
                                 f"(allowed: {', '.join(sorted(node))}, or a parameter "
                                 f"key {'/'.join(PARAM_SECTIONS)}.*)")
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, {})
        else:
            raise SweepError(f"sweep key {key!r}: {where} is a value, not a table or a list")


def apply_values(base: Scenario, values: Mapping[str, Any], origin: str = "sweep") -> Scenario:
    """``base`` with the dotted keys of ``values`` set, validated (ScenarioError
    becomes a one-line :class:`SweepError`)."""
    data = _plain(base.model_dump())
    for k, v in values.items():
        _set(data, k, copy.deepcopy(v))
    try:
        return _validate(data, origin)
    except ScenarioError as err:
        raise SweepError(_one_line(err).removeprefix("invalid scenario ")) from None


def _one_line(err: Exception) -> str:
    return " ".join(str(err).split())


@dataclass(frozen=True)
class _Dist:
    kind: str
    args: tuple[Any, ...]

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "normal":
            return float(rng.normal(self.args[0], self.args[1]))
        return copy.deepcopy(self.args[int(rng.integers(len(self.args)))])


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _dist(key: str, spec: Any) -> _Dist:
    where = f"sweep.random.{key!r}"
    if not isinstance(spec, dict) or len(spec) != 1:
        raise SweepError(f"{where} = {spec!r}: must be one distribution, "
                         + ", ".join(f"{{ {k} = {v} }}" for k, v in DISTRIBUTIONS.items()))
    (kind, args), = spec.items()
    if kind not in DISTRIBUTIONS:
        raise SweepError(f"{where}: unknown distribution {kind!r} (allowed: "
                         f"{', '.join(DISTRIBUTIONS)})")
    if not isinstance(args, list) or not args:
        raise SweepError(f"{where} = {{ {kind} = {args!r} }}: must be a non-empty list "
                         f"{DISTRIBUTIONS[kind]}")
    if kind in ("uniform", "normal"):
        if len(args) != 2 or not all(_number(a) for a in args):
            raise SweepError(f"{where} = {{ {kind} = {args!r} }}: must be two finite numbers "
                             f"{DISTRIBUTIONS[kind]}")
        if kind == "uniform" and not args[0] < args[1]:
            raise SweepError(f"{where} = {{ uniform = {args!r} }}: low must be < high")
        if kind == "normal" and not args[1] > 0:
            raise SweepError(f"{where} = {{ normal = {args!r} }}: std must be > 0")
    return _Dist(kind, tuple(args))


def _seeds(value: Any) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise SweepError(f"sweep.seeds = {value}: a count must be >= 1 (or give a list "
                             "of seeds)")
        return tuple(range(value))
    if (isinstance(value, list) and value
            and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)):
        if len(set(value)) != len(value):
            raise SweepError(f"sweep.seeds = {value!r}: repeated seeds")
        return tuple(value)
    raise SweepError(f"sweep.seeds = {value!r}: must be a count >= 1 or a non-empty list of "
                     "integers >= 0")


@dataclass(frozen=True)
class SweepSpec:
    """A parsed ``[sweep]`` over a base scenario; :meth:`runs` gives the concrete runs."""

    base: Scenario
    grid: dict[str, list[Any]]
    random: dict[str, _Dist]
    n: int
    seed: int
    seeds: tuple[int, ...] | None
    origin: str

    @property
    def keys(self) -> list[str]:
        """The swept keys, as written (grid, random, then ``sensors.seed`` for seeds)."""
        return list(self.grid) + list(self.random) + (["sensors.seed"] if self.seeds else [])

    @property
    def n_runs(self) -> int:
        """Number of runs."""
        cells = math.prod(len(v) for v in self.grid.values())
        return cells * (self.n if self.random else 1) * (len(self.seeds) if self.seeds else 1)

    def runs(self, check: bool = True) -> list[Run]:
        """The concrete runs in order; with ``check``, each is prepared (parameters, IK,
        gains) so that a bad one is named before any run starts."""
        rng = np.random.default_rng(self.seed)
        samples = [{k: d.draw(rng) for k, d in self.random.items()}
                   for _ in range(self.n if self.random else 1)]
        cells = list(itertools.product(*self.grid.values())) if self.grid else [()]
        seeds: Sequence[int | None] = self.seeds if self.seeds else (None,)
        out: list[Run] = []
        for c, cell in enumerate(cells):
            for sample in samples:
                for s in seeds:
                    values = dict(zip(self.grid, cell, strict=True)) | sample
                    if s is not None:
                        values["sensors.seed"] = s
                    sc = apply_values(self.base, values, f"{self.origin} run {len(out)}")
                    if check:
                        try:
                            prepare(sc)
                        except InputError as err:
                            raise SweepError(f"{self.origin}: run {len(out)} "
                                             f"({_show(values)}): {_one_line(err)}") from None
                    out.append(Run(len(out), sc, values, c))
        return out


def _show(values: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in values.items())


def sweep_from_dict(data: Mapping[str, Any], origin: str = "<dict>",
                    n: int | None = None, seed: int | None = None) -> SweepSpec:
    """Parse a scenario mapping with a ``sweep`` table (``n``, ``seed`` override the
    table's).  Raises :class:`SweepError` (or ScenarioError for the base scenario)."""
    data = dict(data)
    table = data.pop("sweep", None)
    if not isinstance(table, dict):
        raise SweepError(f"{origin}: no [sweep] table (nothing to sweep; `quadmanip "
                         "simulate` flies a single scenario)")
    base = _validate(data, origin)
    if base.is_rig:
        raise SweepError(f"{origin}: sweeps run missions, not rig scenarios (rig = "
                         f"{base.rig!r})")
    bad = [k for k in table if k not in _SWEEP_KEYS]
    if bad:
        raise SweepError(f"sweep.{bad[0]}: unknown key (allowed: {', '.join(_SWEEP_KEYS)})")
    grid = table.get("grid", {})
    rand = table.get("random", {})
    for name, t in (("grid", grid), ("random", rand)):
        if not isinstance(t, dict):
            raise SweepError(f"sweep.{name} = {t!r}: must be a table of dotted keys")
    if (dup := [k for k in grid if k in rand]):
        raise SweepError(f"sweep key {dup[0]!r}: in both [sweep.grid] and [sweep.random]")
    seeds = _seeds(table["seeds"]) if "seeds" in table else None
    if seeds is not None and ("sensors.seed" in grid or "sensors.seed" in rand):
        raise SweepError("sweep.seeds: sensors.seed is also swept in grid/random")
    n_table = table.get("n")
    n_eff = n if n is not None else n_table
    if rand:
        if n_eff is None:
            raise SweepError("sweep.n: missing (required with [sweep.random]: the number of "
                             "random samples)")
        if isinstance(n_eff, bool) or not isinstance(n_eff, int) or n_eff < 1:
            raise SweepError(f"sweep.n = {n_eff!r}: must be an integer >= 1")
    elif n_eff is not None:
        raise SweepError(f"sweep.n = {n_eff!r}: only with a [sweep.random] table (grid and "
                         "seeds give their own counts)")
    seed_eff = seed if seed is not None else table.get("seed", 0)
    if isinstance(seed_eff, bool) or not isinstance(seed_eff, int) or seed_eff < 0:
        raise SweepError(f"sweep.seed = {seed_eff!r}: must be an integer >= 0")
    if not grid and not rand and seeds is None:
        raise SweepError(f"{origin}: [sweep] sweeps nothing (give [sweep.grid], "
                         "[sweep.random] or seeds)")
    for key, vals in grid.items():
        if not isinstance(vals, list):
            raise SweepError(f"sweep.grid.{key!r} = {vals!r}: must be a list of values")
        if not vals:
            raise SweepError(f"sweep.grid.{key!r} = []: empty grid (give at least one value)")
        for v in vals:
            _check_value(base, key, v, f"sweep.grid.{key!r} value {v!r}")
    dists = {k: _dist(k, v) for k, v in rand.items()}
    for key, d in dists.items():
        if d.kind == "choice":
            for v in d.args:
                _check_value(base, key, v, f"sweep.random.{key!r} choice {v!r}")
        elif d.kind == "uniform":
            for v in d.args:  # both ends: a range that crosses a bound is refused
                _check_value(base, key, float(v), f"sweep.random.{key!r} uniform end {v!r}")
        else:
            _check_value(base, key, float(d.args[0]), f"sweep.random.{key!r} normal mean "
                                                      f"{d.args[0]!r}")
    if seeds is not None:
        _check_value(base, "sensors.seed", seeds[0], f"sweep.seeds {seeds[0]}")
        if base.estimator == "none" and "estimator" not in grid and "estimator" not in rand:
            raise SweepError("sweep.seeds: the scenario flies the true state (estimator = "
                             "\"none\"): sensor seeds change nothing (set estimator = \"dcm\")")
    return SweepSpec(base, {k: list(v) for k, v in grid.items()}, dists,
                     int(n_eff) if rand else 1, int(seed_eff), seeds, origin)


def _check_value(base: Scenario, key: str, value: Any, what: str) -> None:
    try:
        sc = apply_values(base, {key: value}, what)
        sc.system_params()  # parameter overrides are only checked when loaded
    except SweepError as err:
        msg = str(err)
        raise SweepError(msg if msg.startswith(what) else f"{what}: {msg}") from None
    except InputError as err:
        raise SweepError(f"{what}: {_one_line(err)}") from None


def _read(source: str | Path) -> tuple[dict[str, Any], str]:
    if isinstance(source, str) and source in BUILTIN_SCENARIOS:
        text = resources.files("quadmanip").joinpath("data", "scenarios",
                                                    f"{source}.toml").read_text("utf-8")
        origin = f"built-in {source!r}"
    else:
        path = Path(source)
        if not path.is_file():
            raise SweepError(f"scenario {str(source)!r}: no such file, and not a built-in "
                             f"scenario (allowed: {', '.join(BUILTIN_SCENARIOS)})")
        text = path.read_text("utf-8")
        origin = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SweepError(f"{origin}: TOML syntax error: {err}") from None
    return data, origin


def load_sweep(source: str | Path, n: int | None = None, seed: int | None = None
               ) -> SweepSpec:
    """Load a scenario TOML with a ``[sweep]`` table (see the module docstring)."""
    data, origin = _read(source)
    return sweep_from_dict(data, origin, n=n, seed=seed)


def load_base(source: str | Path) -> tuple[Scenario, bool]:
    """The scenario of a file without its ``[sweep]`` table, and whether it had one
    (``quadmanip simulate`` flies the base scenario and says the table was ignored)."""
    if isinstance(source, str) and source in BUILTIN_SCENARIOS:
        from ..sim import load_scenario

        return load_scenario(source), False
    data, origin = _read(source)
    had = data.pop("sweep", None) is not None
    return _validate(data, origin), had


def runs_digest(runs: Sequence[Run]) -> str:
    """SHA-256 of the runs' scenarios (a resumed sweep must be the same sweep)."""
    h = hashlib.sha256()
    for r in runs:
        h.update(json.dumps(r.scenario.model_dump(mode="json"), sort_keys=True).encode())
    return h.hexdigest()


def mission_runs(n: int, seed: int = 0, knobs: Any = None, controller: str | None = None,
                 estimator: str | None = None) -> list[Run]:
    """``n`` random missions of :func:`quadmanip.sim.missions.random_missions` as runs;
    each row records ``mission.seed``, ``mission.index``, ``mission.targets``,
    ``mission.payloads`` and ``mission.payload_mass_max`` [kg] (0 without payload)."""
    from ..sim.missions import MissionKnobs, random_missions

    kn = knobs if knobs is not None else MissionKnobs()
    if controller is not None:
        kn = MissionKnobs.make(**(kn.model_dump() | {"controller": controller}))
    out = []
    for i, sc in enumerate(random_missions(n, seed=seed, knobs=kn)):
        if estimator is not None:
            sc = apply_values(sc, {"estimator": estimator}, f"mission {i}")
        values = {"mission.seed": seed, "mission.index": i, "mission.targets": len(sc.target),
                  "mission.payloads": len(sc.payload),
                  "mission.payload_mass_max": max((p.mass for p in sc.payload), default=0.0)}
        out.append(Run(i, sc, values, 0))
    return out
