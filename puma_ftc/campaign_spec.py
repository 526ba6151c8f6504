"""A campaign spec (TOML) as data: sections, parameters, and the list of runs it asks for.

``load_spec(path)`` / ``parse_spec(dict)`` check everything (single values, axes and
distributions in :mod:`puma_ftc.campaign_values`) before anything runs: unknown
sections or keys, unknown parameters, empty ranges, values of the wrong type or sign
(gains are checked by their controller's own gains class), fault onsets outside the run,
parameters that no run uses. Every message names the key. ``Spec.runs()`` expands the grid,
the random draws and the per-controller gains into one :class:`Run` per row, each keyed by
a stable hash of its parameters and options. The format is documented in
``docs/campaigns.md``; the parameters are :data:`campaign_build.PARAMS`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ._toml import dumps, tomllib
from .batch_metrics import FAULT_KEYS, INTEGRALS
from .campaign_build import (DEFAULT_ROBOT, PARAMS, SCENARIO_BASES, default_scenario, n_joints,
                             onsets_differ, robot_of)
from .campaign_checks import check_runs
from .campaign_gains import check_gains, gain_axes
from .campaign_own import parse_controllers
from .campaign_own_scenarios import parse_scenarios
from .campaign_values import (DISTRIBUTIONS, MAX_RUNS, SpecError, axis_values, canonical,
                              check_keys, distribution)
from .controllers import CONTROLLERS

SPEC_VERSION = 1


SECTIONS = ("campaign", "options", "controllers", "scenarios", "args", "fixed", "grid",
            "random", "gains", "plot")
CAMPAIGN_KEYS = {"name": str, "seed": int, "draws": int, "batch": int, "plant": str}
OPTION_KEYS = {"rate": float, "substeps": int, "duration": float, "max_speed": float,
               "torque_limit": float}
PLOT_KEYS = {"x": str, "y": str, "metric": str}
PLANTS = ("auto", "closed-form", "pinocchio")
DEFAULTS = {"scenario": "test1", "controller": "aft2bc"}


@dataclass(frozen=True)
class Run:
    """One row: ``params`` (name → canonical value), its ``key`` (stable hash) and ``index``
    (position in the spec's expansion)."""

    index: int
    key: str
    params: dict


@dataclass
class Spec:
    """A checked campaign spec; :meth:`runs` lists its rows.

    From [campaign]: ``name``; ``seed`` of the random draws; ``draws``: their number per
    grid point; ``batch``: max runs per lock-step batch; ``plant``: "auto" (batched
    controllers on the closed form, the others on Pinocchio), "closed-form" or "pinocchio"
    (every run on that plant).
    ``options``: [options] (``SimOptions`` keywords); ``fixed``: {parameter: canonical
    value}; ``grid``: {parameter: [canonical values]}; ``random``: {parameter:
    :class:`campaign_values.Distribution`}; ``gains``: {controller:
    {"gains.<controller>.<field>": [values]}}; ``plot``: [plot] (x, y, metric); ``source``:
    the TOML text (of a dict spec: the dict written as TOML), which a campaign copies to
    ``OUT/spec.toml``. ``n_joints``: the joints of every run (the robots of a spec have
    as many); ``robots``: the robot presets its rows run on (the PUMA unless the spec sets
    ``robot``); ``controllers``: the controllers of one's own of [controllers] ({name:
    :class:`campaign_own.OwnController`}); ``scenarios``: the scenarios of one's own of
    [scenarios] ({name: :class:`campaign_own.OwnScenario`}); ``args``: the keyword
    arguments of their functions, {name: {"args.<name>.<argument>": [values]}} ([args]).
    """

    name: str
    seed: int
    draws: int
    batch: int
    plant: str
    options: dict
    fixed: dict
    grid: dict
    random: dict
    gains: dict
    plot: dict
    source: str = ""
    n_joints: int = 3
    robots: tuple = (DEFAULT_ROBOT,)
    controllers: dict = field(default_factory=dict)
    scenarios: dict = field(default_factory=dict)
    args: dict = field(default_factory=dict)
    _runs: list = field(default=None, repr=False)

    def runs(self) -> list[Run]:
        """The rows, expanded once: for each grid point (product of the axes), each draw,
        each combination of its controller's gains and of its scenario's arguments."""
        if self._runs is None:
            self._runs = _expand(self)
        return self._runs

    def params(self) -> list[str]:
        """Every parameter some run sets, in spec order."""
        seen = dict.fromkeys(["scenario", "controller"])
        for run in self.runs():
            seen.update(dict.fromkeys(run.params))
        return list(seen)


def load_spec(path) -> Spec:
    """Read and check the TOML spec file ``path``; SpecError if it is not valid TOML or
    fails a check. The files of [controllers] and [scenarios] are found from ``path``'s
    folder."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(f"{path}: not a text file in UTF-8 (as TOML must be): {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    return parse_spec(data, source=text, base=path.parent)


def parse_spec(data: dict, source: str = "", base=None) -> Spec:
    """Check a spec given as a dict ``data`` (the parsed TOML); raise :class:`SpecError`.
    ``source``: the TOML text, kept as ``Spec.source`` (default: ``data`` written as TOML);
    ``base``: the folder the relative files of [controllers] and [scenarios] are in (None:
    the current one)."""
    check_keys(data, SECTIONS, "the top level")
    camp = _typed(data.get("campaign", {}), CAMPAIGN_KEYS, "campaign")
    options = _typed(data.get("options", {}), OPTION_KEYS, "options")
    plot = _typed(data.get("plot", {}), PLOT_KEYS, "plot")
    plant = camp.get("plant", "auto")
    if plant not in PLANTS:
        raise SpecError(f"campaign.plant = {plant!r}: must be one of {', '.join(PLANTS)}")
    for key in ("draws", "batch"):
        if camp.get(key, 1) < 1:
            raise SpecError(f"campaign.{key} = {camp[key]}: must be >= 1")
    if camp.get("seed", 0) < 0:
        raise SpecError(f"campaign.seed = {camp['seed']}: must be >= 0")
    _check_options(options)
    own = parse_controllers(data.get("controllers", {}), Path(base or "."), CONTROLLERS)
    scenarios, args = parse_scenarios(data.get("scenarios", {}), Path(base or "."),
                                      SCENARIO_BASES, data.get("args", {}),
                                      options.get("duration"))
    mine = {"controller": own, "scenario": scenarios}
    flat = {s: _flat(data.get(s, {}), s) for s in ("fixed", "grid", "random")}
    names = [k for table in flat.values() for k in table]
    twice = sorted({k for k in names if names.count(k) > 1})
    if twice:
        raise SpecError(f"{twice[0]} is set in more than one of [fixed], [grid], [random]")
    robots, n = _robots(flat)
    if plant == "closed-form" and robots != (DEFAULT_ROBOT,):
        raise SpecError(f"campaign.plant = 'closed-form' is the PUMA's; the spec runs on "
                        f"{', '.join(r for r in robots if r != DEFAULT_ROBOT)}: use 'auto' "
                        "or 'pinocchio'")
    fixed = {k: canonical(k, v, "fixed", _param(k, mine), n) for k, v in flat["fixed"].items()}
    grid = {k: [canonical(k, v, "grid", _param(k, mine), n) for v in axis_values(k, v, "grid")]
            for k, v in flat["grid"].items()}
    random = {k: distribution(k, v, n, _param(k, mine)) for k, v in flat["random"].items()}
    given = gain_axes(data.get("gains", {}), own)
    draws = camp.get("draws", 1)
    if random and "draws" not in camp:
        raise SpecError("[random] needs campaign.draws (the number of draws)")
    if draws > 1 and not random:
        raise SpecError(f"campaign.draws = {draws} but [random] is empty")
    if "seed" in camp and not random:
        raise SpecError(f"campaign.seed = {camp['seed']} seeds the [random] draws, and there are "
                        "none (the measurement-noise seed is the parameter seed, e.g. [fixed] "
                        "seed = 1)")
    _check_run_count(grid, fixed, random, draws, given, args)  # before the gains are built
    gains = check_gains(given, rate=options.get("rate", 1000.0), robots=robots)
    spec = Spec(name=camp.get("name", "campaign"), seed=camp.get("seed", 0), draws=draws,
                batch=camp.get("batch", 500), plant=plant, options=options, fixed=fixed,
                grid=grid, random=random, gains=gains, plot=plot, source=source or dumps(data),
                n_joints=n, robots=robots, controllers=own, scenarios=scenarios, args=args)
    check_runs(spec)
    _check_plot(spec)
    return spec


METRICS = (*INTEGRALS, "max_abs_u", "chattering", *FAULT_KEYS)  # metrics.indices' keys


def _param(name, own):
    """The :class:`campaign_build.Param` of parameter ``name`` in a spec whose controllers
    and scenarios of one's own are ``own`` ({"controller": names, "scenario": names}): the
    choices of controller and scenario include them (None for a name that is no
    parameter, for :func:`campaign_values.canonical` to report)."""
    param = PARAMS.get(name)
    if own.get(name):
        return replace(param, choices=(*param.choices, *own[name]))
    return param


def _check_plot(spec: Spec) -> None:
    if spec.plot.get("metric", "IAE") not in METRICS:
        raise SpecError(f"plot.metric = {spec.plot['metric']!r}: must be one of {', '.join(METRICS)}")
    list_gains = {k for axes in (*spec.gains.values(), *spec.args.values())
                  for k, values in axes.items() if any(isinstance(v, list) for v in values)}
    scalars = [k for k in spec.params() if k not in list_gains and k not in spec.random
               and (k not in PARAMS or PARAMS[k].kind != "vector")]
    for axis in ("x", "y"):
        name = spec.plot.get(axis)
        if name is None:
            continue
        if name not in scalars:
            raise SpecError(f"plot.{axis} = {name!r}: must be a scalar parameter the runs set "
                            f"in [fixed], [grid], [gains] or [args] ({', '.join(scalars)}; a "
                            "[random] one takes a new value in every draw)")
    x, y = plot_axes(spec.grid, spec.plot)
    if y is not None and x is None:
        raise SpecError(f"plot.y = {y!r} needs a plot.x (no swept grid axis to default it to)")
    if y is not None and y == x:
        raise SpecError(f"plot.y = {y!r} is also plot.x" + ("" if "x" in spec.plot else
                        " (by default the first swept grid axis)") + ": set another plot.x")


def plot_axes(grid: dict, plot: dict):
    """(x, y) of the heat maps: ``plot``'s (the spec's [plot]) ``x`` and ``y``, by default
    the first two swept scalar axes of ``grid`` (the spec's [grid]) other than
    ``controller``; None where there is none."""
    swept = [k for k, v in grid.items() if len(v) > 1 and k != "controller"
             and (k not in PARAMS or PARAMS[k].kind != "vector")]
    x = plot.get("x", swept[0] if swept else None)
    y = plot.get("y", next((k for k in swept if k != x), None))
    return x, y


def _typed(table, types, where):
    check_keys(table, types, f"[{where}]")
    out = {}
    for key, value in table.items():
        want = types[key]
        ok = isinstance(value, want) or (want is float and isinstance(value, int))
        if isinstance(value, bool) or not ok:
            raise SpecError(f"{where}.{key} = {value!r}: must be {want.__name__}")
        try:
            out[key] = want(value)
        except OverflowError:  # an integer of 400 digits as a float
            raise SpecError(f"{where}.{key} = {value!r}: must be finite") from None
    return out


def _check_options(options):
    from .simulate import SimOptions, sample_count
    try:
        opts = SimOptions(**options)
    except ValueError as exc:
        raise SpecError(f"[options]: {exc}") from None
    if "duration" in options:
        try:
            sample_count(opts.duration, opts.rate)  # as simulate counts
        except ValueError as exc:
            raise SpecError(f"options.duration = {opts.duration}: {exc}") from None


def _flat(table, where, prefix=""):
    """Nested TOML tables to dotted names, stopping at distributions and range tables."""
    if not isinstance(table, dict):
        raise SpecError(f"[{where}] must be a table")
    out = {}
    for key, value in table.items():
        name = prefix + key
        if isinstance(value, dict) and not (set(value) & {*DISTRIBUTIONS, "range", "linspace"}):
            inner = _flat(value, where, name + ".")
        else:
            inner = {name: value}
        for k, v in inner.items():  # TOML keeps "fault.scale" and fault.scale apart
            if k in out:
                raise SpecError(f"{k} is set twice in [{where}] (quoted and dotted, or in a "
                                "table of its own)")
            out[k] = v
    return out


def _robots(flat: dict) -> tuple[tuple, int]:
    """(the robot presets a spec's rows run on, their number of joints), from its
    [fixed], [grid] and [random] as :func:`_flat` gives them; SpecError for a robot that
    is not a preset, or robots of different joint counts (their vector parameters and
    per-joint columns would differ)."""
    where = {"fixed": [flat["fixed"].get("robot")], "grid": [], "random": []}
    if "robot" in flat["grid"]:
        where["grid"] = axis_values("robot", flat["grid"]["robot"], "grid")
    if "robot" in flat["random"]:
        where["random"] = list(distribution("robot", flat["random"]["robot"]).args)
    names = [canonical("robot", v, s) for s, values in where.items() for v in values
             if v is not None]
    robots = tuple(dict.fromkeys(names)) or (DEFAULT_ROBOT,)
    counts = {}
    for robot in robots:
        try:
            counts[robot] = n_joints(robot)
        except (OSError, ValueError, ImportError) as exc:  # its model files missing here
            raise SpecError(f"robot = {robot!r}: cannot load it: {exc}") from None
    if len(set(counts.values())) > 1:
        shown = ", ".join(f"{r} {c}" for r, c in counts.items())
        raise SpecError(f"robot: the robots of one campaign must have as many joints "
                        f"(their vectors and per-joint columns are one per joint); joints: "
                        f"{shown}")
    return robots, counts[robots[0]]


def _expand(spec: Spec) -> list[Run]:
    rng = np.random.default_rng(spec.seed)
    draws = [{d.name: canonical(d.name, d.draw(rng), "random", _param(d.name, {
                                "controller": spec.controllers, "scenario": spec.scenarios}),
                                spec.n_joints)
              for d in spec.random.values()} for _ in range(spec.draws)]
    axes = list(spec.grid.items())
    runs = []
    for point in itertools.product(*(values for _, values in axes)):
        for drawn in draws:
            base = {**DEFAULTS, **spec.fixed, **dict(zip((k for k, _ in axes), point)), **drawn}
            if "scenario" not in {*spec.fixed, *spec.grid, *drawn}:  # the robot's own default
                base["scenario"] = default_scenario(robot_of(base))
            own = [*spec.gains.get(base["controller"], {}).items(),  # its gain axes, and
                   *spec.args.get(base["scenario"], {}).items()]  # its scenario's arguments
            for gains in itertools.product(*(v for _, v in own)):
                params = {**base, **dict(zip((k for k, _ in own), gains))}
                key = run_key(params, spec.options, spec.plant,
                              spec.controllers.get(params["controller"]),
                              spec.scenarios.get(params["scenario"]))
                runs.append(Run(len(runs), key, params))
    return runs


def run_key(params: dict, options: dict, plant: str, own=None, scenario=None) -> str:
    """Stable hash (16 hex digits of SHA-256) of a row: its parameters ``params``, the
    spec's [options] ``options`` and the ``plant`` choice, with :data:`SPEC_VERSION`; a row
    of a controller of one's own (``own``, a :class:`campaign_own.OwnController`) also
    hashes its NAME and its file's SHA-256, not the file's path; so does a row of a
    scenario of one's own (``scenario``, a :class:`campaign_own.OwnScenario`). A row
    with q̇ noise and no q noise also hashes the noise stream it draws (since 2026-12-17 q's
    draws are made whatever noise_q, which changed its q̇ noise): a table written before
    runs it once more, not resumed with the old stream's numbers. So does a row whose
    faulty joints start at different times (:func:`campaign_build.onsets_differ`): since
    2026-12-17 the default recovery band of each joint is of the second before the run's
    first onset, not the joint's own."""
    row = {"v": SPEC_VERSION, "params": params, "options": options, "plant": plant}
    if own is not None:
        row["own"] = f"{own.attribute}:{own.digest}"
    if scenario is not None:
        row["own_scenario"] = f"{scenario.attribute}:{scenario.digest}"
    if params.get("noise.dq", 0.0) > 0 and not params.get("noise.q", 0.0) > 0:
        row["noise_stream"] = 2
    robot = robot_of(params)
    if scenario is None and onsets_differ(params.get("scenario", default_scenario(robot)),
                     params.get("fault.kind", "additive"), params.get("fault.onset"),
                     params.get("fault.joints"), robot):
        row["band_window"] = 2  # the default band's window moved for these on 2026-12-17
    blob = json.dumps(row, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _check_run_count(grid, fixed, random, draws, gains, args=None) -> None:
    """SpecError if the spec asks for more than :data:`MAX_RUNS` runs, counted before they
    are expanded: for each controller its grid points × draws × its own gain combinations
    (``gains``: {controller: {field: values}}); a controller drawn at random counts as the
    one with the most; and for each scenario the combinations of its arguments (``args``:
    {scenario: {argument: values}}), a scenario drawn at random counting as the one with
    the most."""
    args = {s: math.prod(map(len, axes.values())) for s, axes in (args or {}).items()}
    if "scenario" in grid:
        scenario = sum(args.get(s, 1) for s in grid["scenario"])
    elif "scenario" in random:
        scenario = max(args.get(s, 1) for s in random["scenario"].args)
    else:
        scenario = args.get(fixed.get("scenario"), 1)
    points = draws * scenario * math.prod(len(v) for k, v in grid.items()
                                          if k not in ("controller", "scenario"))
    combos = {c: math.prod(map(len, axes.values())) for c, axes in gains.items()}
    if "controller" in random:
        count = points * max(combos.get(c, 1) for c in random["controller"].args)
    else:
        controllers = grid.get("controller") or [fixed.get("controller", DEFAULTS["controller"])]
        count = points * sum(combos.get(c, 1) for c in controllers)
    if count > MAX_RUNS:
        sizes = [f"{k}: {len(v)} values" for k, v in grid.items()] + [f"draws: {draws}"]
        sizes += [f"{c}'s gains: {n} combinations" for c, n in combos.items() if n > 1]
        sizes += [f"{s}'s args: {n} combinations" for s, n in args.items() if n > 1]
        raise SpecError(f"the spec asks for {count:.3g} runs, more than {MAX_RUNS:,} "
                        f"({', '.join(sizes)})")
