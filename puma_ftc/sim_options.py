"""How a run is sampled: its options (:class:`SimOptions`: rate, substeps, saturation,
measurement noise, divergence bound, duration), its sample count and times, and its
measurement noise; re-exported by :mod:`puma_ftc.simulate`, their documented home."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._numbers import real_array, whole_number
from .controllers.base import check_positive


@dataclass(frozen=True)
class SimOptions:
    """How to run the loop.

    ``rate``: controller sample rate, Hz. ``substeps``: RK4 steps per sample.
    ``torque_limit``: actuator saturation |u| ≤ limit, N·m (scalar or per joint; None: off).
    ``noise_q``, ``noise_dq``: standard deviation of Gaussian measurement noise on q [rad]
    and q̇ [rad/s] (scalar or per joint). ``seed``: seed of that noise: one generator,
    ``np.random.default_rng(seed)``, draws q's noise for every sample of the run, then q̇'s
    (q's draws are made even when ``noise_q`` is 0, so for one seed q̇'s noise does not
    depend on ``noise_q``; both depend on the run's number of samples).
    ``max_speed``: |q̇| bound beyond which the run counts as diverged, rad/s.
    ``duration``: overrides the scenario's duration, s; its parts keep their own times (the
    payload ramp of ``test1`` still spans the scenario's 25 s): to size them to the run,
    make the scenario of that duration (``get_scenario(name, duration=...)``,
    ``scenarios.checked_scenario``), as ``puma-ftc --duration`` does.
    ``rate``, ``max_speed`` and ``duration`` are stored as Python floats, ``substeps`` and
    ``seed`` (a non-negative integer) as Python ints, ``torque_limit``, ``noise_q`` and
    ``noise_dq`` as a float or a tuple of floats (hashable, and equal when given alike:
    ``0`` and ``[0, 0, 0]`` are not equal options, though they run the same).
    ValueError, naming the field, for a value that is not a number (a string, a bool, None)
    or is out of range; a run also refuses a per-joint value whose length is not its
    number of joints (:meth:`check_joints`).
    """

    rate: float = 1000.0
    substeps: int = 1
    torque_limit: float | tuple | None = None
    noise_q: float | tuple = 0.0
    noise_dq: float | tuple = 0.0
    seed: int = 0
    max_speed: float = 100.0
    duration: float | None = None

    def __post_init__(self):
        # kept as Python floats: with a float32 rate, k / rate would be float32 times
        for name in ("rate", "max_speed") + (("duration",) if self.duration is not None else ()):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        object.__setattr__(self, "substeps", whole_number(self.substeps, "substeps"))
        object.__setattr__(self, "seed", whole_number(self.seed, "seed", 0))
        for name in ("noise_q", "noise_dq"):
            v = _per_joint_array(getattr(self, name), name)
            if not np.all(np.isfinite(v)) or np.any(v < 0):
                raise ValueError(f"{name} must be non-negative and finite, got "
                                 f"{getattr(self, name)!r}")
            object.__setattr__(self, name, _as_value(v))
        if self.torque_limit is not None:
            v = _per_joint_array(self.torque_limit, "torque_limit")
            if not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise ValueError(f"torque_limit must be positive and finite (None: no limit), got "
                                 f"{self.torque_limit!r}")
            object.__setattr__(self, "torque_limit", _as_value(v))

    def check_joints(self, n: int) -> None:
        """ValueError, naming the field, if ``noise_q``, ``noise_dq`` or ``torque_limit``
        is per joint with a length other than ``n`` (a run of ``n`` joints calls this)."""
        for name in ("noise_q", "noise_dq", "torque_limit"):
            value = getattr(self, name)
            if value is not None and np.size(value) not in (1, n):
                raise ValueError(f"{name} has {np.size(value)} entries for {n} joints (give one "
                                 f"value, or one per joint): {value!r}")


def _per_joint_array(value, name: str) -> np.ndarray:
    """``value`` (a number, or one per joint) as a float array; ValueError naming ``name``
    for anything else (numpy would read "150" as 150 and True as 1)."""
    v = real_array(value)
    if v is None or v.ndim > 1 or v.size == 0:
        raise ValueError(f"{name} must be a number or one number per joint, got {value!r}")
    return v


def _as_value(v: np.ndarray):
    """A checked per-joint array as SimOptions stores it: a float, or a tuple of floats."""
    return float(v) if v.ndim == 0 else tuple(float(x) for x in v)


def check_options(options) -> None:
    """ValueError unless ``options`` is a :class:`SimOptions` (a dict of its fields is
    not: ``SimOptions(**those)`` makes one)."""
    if not isinstance(options, SimOptions):  # a dict had no attribute 'duration'
        raise ValueError(f"options must be a SimOptions, got {type(options).__name__}: "
                         "SimOptions(**those) makes one")


MAX_SAMPLES = 2 ** 53  # sample indices k are exact as floats up to here


def sample_count(duration: float, rate: float) -> int:
    """The number of control steps of a run of ``duration`` s at ``rate`` Hz (its samples
    are 0 … steps). ValueError unless that is a whole number (to 1e-6 samples) of at least
    one: the run would end before ``duration``, and a fault's onset could lie after its
    last sample though inside the duration it was checked against; ValueError too past
    2**53 samples, where sample indices stop being exact as floats (and no run could be
    stored: numpy would fail with "Maximum allowed dimension exceeded")."""
    exact = duration * rate
    if not exact <= MAX_SAMPLES:  # also inf and nan
        raise ValueError(f"duration {duration} s is {exact:.3g} samples at {rate:g} Hz: more "
                         f"than 2**53, the most a run can have")
    if exact < 1 - 1e-6:
        raise ValueError(f"duration {duration} s is shorter than one sample at {rate:g} Hz")
    steps = int(round(exact))
    if abs(exact - steps) > 1e-6:
        # k / rate itself passes this check: printed in full (repr), it can be given back
        take = [repr(k / rate) for k in (math.floor(exact), math.ceil(exact)) if k >= 1]
        raise ValueError(f"duration {duration} s is {exact!r} samples at {rate:g} Hz, not a "
                         f"whole number: take {' or '.join(take)} s")
    return steps


MEMINFO = "/proc/meminfo"  # what available_memory reads (a test gives its own of each)
PROC_CGROUP = "/proc/self/cgroup"  # this process's control groups
CGROUP = "/sys/fs/cgroup"  # where they are mounted


def available_memory() -> float | None:
    """Bytes of memory a new allocation can have here: Linux's MemAvailable plus SwapFree
    (/proc/meminfo, in kiB), and no more than this process's memory cgroups leave it
    (:func:`cgroup_room`: a container's limit, which /proc/meminfo does not show); None
    where neither can be read (no check then: the free pages alone leave out the page
    cache, and would refuse runs that fit)."""
    try:
        with open(MEMINFO, encoding="ascii") as info:
            fields = dict(line.split(":", 1) for line in info if ":" in line)
        kib = float(fields["MemAvailable"].split()[0])
        kib += float(fields.get("SwapFree", "0").split()[0])
        host = kib * 1024.0
    except (OSError, ValueError, IndexError, KeyError, UnicodeDecodeError):
        host = None
    room = cgroup_room()
    return room if host is None else host if room is None else min(host, room)


UNLIMITED = 2.0 ** 60  # bytes: cgroup v1 writes "no limit" as about 2^63


def cgroup_room() -> float | None:
    """Bytes this process's memory control groups can still take: the least, over its own
    group and those above it, of limit − (usage − inactive file cache), the page cache the
    kernel drops before it kills; None where none sets a limit or they cannot be read.
    cgroup v2: ``memory.max``, ``memory.current`` and ``memory.stat``'s ``inactive_file``
    of each group up the tree; v1: ``memory.stat``'s ``hierarchical_memory_limit`` (the
    least of the groups up the tree) and ``total_inactive_file``, ``memory.usage_in_bytes``.
    A group not under :data:`CGROUP` (another namespace's path) counts as its root."""
    try:
        with open(PROC_CGROUP, encoding="utf-8") as groups:
            lines = [line.rstrip("\n").split(":", 2) for line in groups]
    except (OSError, UnicodeDecodeError):
        return None
    rooms = []
    for fields in lines:
        if len(fields) != 3:
            continue
        _, controllers, path = fields
        if controllers == "":  # v2: every group from this one up
            here = _group_dir(Path(CGROUP), path)
            rooms += [_room(d, "memory.max", "memory.current", "inactive_file")
                      for d in (here, *here.parents) if d.is_relative_to(CGROUP)]
        elif "memory" in controllers.split(","):
            rooms.append(_room(_group_dir(Path(CGROUP, "memory"), path), None,
                               "memory.usage_in_bytes", "total_inactive_file"))
    rooms = [r for r in rooms if r is not None]
    return min(rooms) if rooms else None


def _group_dir(mount: Path, path: str) -> Path:
    """The folder of the group at ``path`` under ``mount``, or ``mount`` if it has none
    there (a path with "..": a group outside this namespace)."""
    here = mount / path.lstrip("/")
    return here if ".." not in Path(path).parts and here.is_dir() else mount


def _room(group: Path, limit_file: str | None, usage_file: str, inactive: str) -> float | None:
    """limit − (usage − inactive file cache) of one memory ``group``, at least 0, or None
    where it sets no limit or cannot be read; ``limit_file`` None: v1's
    ``hierarchical_memory_limit`` in ``memory.stat``."""
    try:
        stat = dict(line.split(None, 1) for line in
                    (group / "memory.stat").read_text(encoding="ascii").splitlines() if line)
        text = (group / limit_file).read_text(encoding="ascii").strip() if limit_file \
            else stat["hierarchical_memory_limit"]
        if text == "max" or float(text) >= UNLIMITED:
            return None
        used = float((group / usage_file).read_text(encoding="ascii")) - float(stat[inactive])
    except (OSError, ValueError, KeyError, UnicodeDecodeError):
        return None
    return max(float(text) - max(used, 0.0), 0.0)


def check_record_fits(rows: int, per_row: int, what: str = "run") -> None:
    """MemoryError, before anything is allocated, if a record of ``rows`` samples of
    ``per_row`` float64 numbers exceeds the memory free here (:func:`available_memory`);
    the message names it "the record of the ``what``" (a run, a batch of B runs):
    numpy's lazily backed arrays of such a size were allocated, and the run then thrashed
    or was killed before its first sample (``--rate 1e9``)."""
    need, free = 8.0 * rows * per_row, available_memory()
    if free is not None and need > free:
        raise MemoryError(f"the record of the {what} needs {_bytes(need)} ({rows} samples of "
                          f"{per_row} numbers), more than the {_bytes(free)} free here")


def _bytes(size: float) -> str:
    """``size`` bytes in kB ... PB, to three digits."""
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if size >= scale:
            return f"{size / scale:.3g} {unit}"
    return f"{size / 1e3:.3g} kB"


def sample_times(k, rate: float):
    """The sample times t_k = k / rate [s] of sample indices ``k`` (int or array).

    Not k·dt with dt = 1/rate: that product is not correctly rounded, and at 3 kHz
    51·dt = 0.016999999999999998, so a fault starting at 0.017 s would start a sample late
    (at 1 kHz no onset on the millisecond grid is missed either way)."""
    return k / rate


def measurement_noise(options: SimOptions, rows: int, n: int):
    """(q's noise, q̇'s noise), each (rows, n) or None where its σ is 0, as
    :class:`SimOptions` states: one generator seeded with ``options.seed`` draws q's
    rows × n standard normals (whatever ``noise_q``), then q̇'s."""
    std_q, std_dq = (np.broadcast_to(np.asarray(s, float), (n,))
                     for s in (options.noise_q, options.noise_dq))
    if not (np.any(std_q > 0) or np.any(std_dq > 0)):
        return None, None
    rng = np.random.default_rng(options.seed)
    z = rng.standard_normal((rows, n))
    noise_q = z * std_q if np.any(std_q > 0) else None
    noise_dq = rng.standard_normal((rows, n)) * std_dq if np.any(std_dq > 0) else None
    return noise_q, noise_dq
