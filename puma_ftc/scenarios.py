"""The paper's experiments as plain data: reference + payload + fault + initial state + duration.

Test 1 (Section 4.1) and Test 2 (Section 4.2), plus variants without the fault, without
the payload, or without either. Choices where the paper is silent or ambiguous are stated
in each factory's docstring and in ``docs/scenarios.md``; each is one argument away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from . import faults
from ._numbers import check_bool, is_finite, is_real, real_array
from ._fault_base import _Fault, _validate_fit, checked_onsets
from .reference import OMEGA_EQ50, OMEGA_EQ50_ALT, Cycloid, eq50


@dataclass(frozen=True, eq=False)
class Scenario:
    """One experiment, called ``name``. ``q0`` [rad] and ``dq0`` [rad/s] are the plant's
    initial state, shape (n,) (``dq0`` None: at rest); ``reference`` follows
    :class:`reference.Reference`; ``payload`` is m0(t) [kg] (:mod:`puma_ftc.payloads`);
    ``fault`` maps commanded to applied torque (:mod:`puma_ftc.faults`); ``duration`` in s;
    ``description``: one line of text; ``meta``: the factory's settings (e.g. ``omega``).

    A scenario is equal only to itself, and hashable, as its reference, payload and fault
    are; what it is, a trace's ``meta`` records (its parts described,
    :func:`run_record.describe`)."""

    name: str
    reference: object
    payload: object
    fault: object
    q0: np.ndarray
    duration: float
    dq0: np.ndarray | None = None
    description: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        q0 = real_array(self.q0)  # not ["0", "0", "0"], nor [True, False, True] as [1, 0, 1]
        if q0 is None or q0.ndim != 1 or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 must be a finite 1-D array, got {self.q0!r}")
        _check_duration(self.duration)
        for part, needs, where in (
                ("reference", ("n", "sample"), "puma_ftc.reference"),
                ("payload", ("__call__", "validate"), "puma_ftc.payloads, e.g. CallablePayload"),
                ("fault", ("apply", "active", "onsets", "reset", "validate"),
                 "puma_ftc.faults, e.g. CallableFault")):
            missing = [m for m in needs if not hasattr(getattr(self, part), m)]
            if missing:
                raise TypeError(f"{part} {getattr(self, part)!r} lacks {', '.join(missing)}: "
                                f"see {where}")
        ref_n = self.reference.n
        if callable(ref_n) or not is_real(ref_n):  # a method n(self): make it a property
            raise ValueError(f"reference {type(self.reference).__name__}.n must be its number "
                             f"of joints (an int attribute or property), got {ref_n!r}")
        if ref_n != q0.size:
            raise ValueError(f"reference has {ref_n} joints, q0 has {q0.size}")
        own = getattr(self.fault, "n", None)  # None: a NoFault that fits any robot
        if own is not None and own != q0.size:  # not only at simulate, as "the robot's"
            raise ValueError(f"fault {type(self.fault).__name__} is for {own} joints, the "
                             f"scenario has {q0.size} (q0)")
        # after q0 against the reference: a q0 of the wrong size was blamed on dq0
        dq0 = np.zeros_like(q0) if self.dq0 is None else real_array(self.dq0)
        if dq0 is None or dq0.shape != q0.shape or not np.all(np.isfinite(dq0)):
            raise ValueError(f"dq0 must be finite with the shape of q0 {q0.shape}, got {self.dq0!r}")
        object.__setattr__(self, "q0", q0)
        object.__setattr__(self, "dq0", dq0)

    @property
    def n(self) -> int:
        return self.q0.size

    def validate(self, duration: float | None = None, rate: float | None = None) -> None:
        """Check the fault and payload against this scenario (or a given duration, and
        the controller ``rate``): :meth:`validate_fault`, then the payload's own
        ``validate``."""
        d = self.duration if duration is None else duration
        self.validate_fault(d, rate)
        self.payload.validate(d)

    def validate_fault(self, duration: float, rate: float | None = None) -> None:
        """The fault's own ``validate(n, duration)``, then the rule every fault keeps
        whatever its own check does: ``onsets`` of shape (n,) (or none), each finite one
        inside the run [0, duration) (the metrics would refuse it after the run); with the
        controller ``rate`` [Hz] (as :func:`~puma_ftc.simulate.simulate` checks), at or
        before the run's last sample but one, the last whose torque is applied over a step
        (a fault first active at the last sample never acts, and its metrics would say
        "recovered in 0 s")."""
        self.fault.validate(self.n, duration)
        onsets = checked_onsets(self.fault, self.n)
        _validate_fit(None, onsets, self.n, duration)
        if rate is None:
            return
        from .simulate import sample_count, sample_times

        steps = sample_count(duration, rate)
        last = sample_times(steps - 1, rate)
        stages = self.fault.faults if isinstance(self.fault, faults.Compose) else ()
        for stage in (self.fault, *stages):  # the whole fault, then each stage of a Compose
            own = onsets if stage is self.fault else getattr(stage, "onsets", None)
            if own is None:  # a stage of one's own without onsets: its validate spoke
                continue
            own = np.asarray(own, dtype=float)
            what = "" if stage is self.fault else f" (the composed {type(stage).__name__})"
            late = np.isfinite(own) & (own > last)
            if late.any():
                which = ", ".join(str(j + 1) for j in np.flatnonzero(late))
                raise ValueError(f"fault onset(s) {own[late]} s{what} of joint(s) {which} "
                                 f"(counting from 1) lie after t = {last!r} s, the last "
                                 f"sample whose torque acts in a {duration} s run at "
                                 f"{rate:g} Hz: the fault would never act")
            _check_some_sample_acts(stage, own, steps, rate, what)  # a Compose: per stage

    def replace(self, **changes) -> "Scenario":
        """A copy with the fields named in ``changes`` set to the given values
        (``dataclasses.replace``; checked again, unknown names raise TypeError)."""
        return replace(self, **changes)


#: The PUMA's name, as its scenarios' ``meta["robot"]`` and ``load_puma().name`` give it.
PUMA_NAME = "puma560_3dof"


def _check_some_sample_acts(fault, onsets, steps: int, rate: float, what: str) -> None:
    """ValueError naming the joints of a built-in fault that clears (``end``) or pulses
    (:class:`faults.Intermittent`) whose faulty window holds none of the ``steps`` samples
    whose torque acts (an end within a sample of the onset, pulses shorter than one)."""
    if not isinstance(fault, _Fault) or not (
            isinstance(fault, faults.Intermittent) or np.isfinite(getattr(fault, "end", np.inf)).any()):
        return  # active from its onset on: the onset check above suffices
    from .simulate import sample_times

    finite = np.isfinite(onsets)
    if not finite.any():
        return
    first = int(np.floor(onsets[finite].min() * rate))  # the samples from the first onset on
    t = sample_times(np.arange(max(first, 0), steps), rate)
    acts = np.asarray(fault.active(t[:, None])).any(axis=0) if t.size else np.zeros(fault.n, bool)
    never = finite & ~acts
    if never.any():
        which = ", ".join(str(j + 1) for j in np.flatnonzero(never))
        raise ValueError(f"fault {type(fault).__name__}{what} on joint(s) {which} (counting "
                         f"from 1) is active at no sample of the run at {rate:g} Hz (its "
                         f"onset {onsets[never]} s, end {np.asarray(fault.end)[never]} s): it "
                         "would never act")


TEST1_Q0_DEG = (17.2, 14.3, 17.2)
TEST2_Q0_DEG = (-54.0, -130.0, 125.0)
TEST2_QF_DEG = (36.0, -40.0, 35.0)


def test1(fault: bool = True, payload: bool = True, omega: float = OMEGA_EQ50,
          duration: float = 25.0, payload_steps: int = 0) -> Scenario:
    """Test 1: Eq. (50) sinusoids from q(0) = [17.2, 14.3, 17.2]°, U0 = [350, 360, 320] N·m
    on all joints from t = 12 s, payload 10 → 2 kg linearly over the 25 s run (Fig. 3).

    Choices: ω = 8/(5π) rad/s (``omega=reference.OMEGA_EQ50_ALT`` for 8π/5); the fault is
    a step that stays on; the payload ramp is linear (Fig. 3 is absent from our copy of the
    paper; ``payload_steps`` for a staircase).

    ``fault``/``payload`` False: no fault / no payload (0 kg). ``omega``: ω of Eq. (50)
    [rad/s]. ``duration``: the run [s]; the payload ramp spans the whole run.
    ``payload_steps``: 0, the linear ramp; k >= 2, a staircase of k equal levels from 10 to
    2 kg instead, each held for 1/k of the run (:func:`paper_payload`).
    """
    _check_duration(duration)
    fault, payload = check_bool(fault, "fault"), check_bool(payload, "payload")
    name = "test1" + _suffix(fault, payload)
    return Scenario(
        name=name, reference=eq50(omega), payload=paper_payload(payload, duration, payload_steps),
        fault=faults.test1_fault() if fault else faults.NoFault(),
        q0=np.radians(TEST1_Q0_DEG), duration=duration,
        description=f"Eq. (50) sinusoids at ω = {_omega_text(omega)}, "
                    + ("additive faults of [350, 360, 320] N·m at 12 s" if fault else "no fault")
                    + f", {_payload_text(payload, payload_steps)}",
        meta={"omega": omega, "robot": PUMA_NAME,
              **({"payload_steps": payload_steps} if payload_steps else {})})


def test2(fault: bool = True, payload: bool = True, qf_deg=TEST2_QF_DEG, tf: float = 5.0,
          duration: float = 10.0, payload_steps: int = 0) -> Scenario:
    """Test 2: Eq. (51) cycloids from q(0) = [−54, −130, 125]°, Eq. (52) faults
    (150, 120, 230 N·m at 2, 2, 3 s), payload 10 → 2 kg linearly over the run (Fig. 7).

    Our copy of the paper gives neither end points nor t_f (a passage is missing after
    Eq. (51)), nor Fig. 7. Choices: q_d(0) = q(0) (no initial error); q_d(t_f) = [36, −40, 35]°, i.e.
    +90°, +90°, −90° (a large motion that brings the arm from folded to reaching); t_f = 5 s,
    so both fault onsets fall during the motion; a 10 s run so the hold after t_f shows the
    recovery; each fault held to the end; the payload a linear ramp, as in Test 1.

    ``fault``/``payload`` False: no fault / no payload (0 kg). ``qf_deg``: q_d(t_f) [deg];
    ``tf``: t_f [s]; ``duration``: the run [s]; the payload ramp spans the whole run.
    ``payload_steps``: as :func:`test1`'s (0: the ramp; k >= 2: a staircase of k levels).
    """
    _check_duration(duration)
    fault, payload = check_bool(fault, "fault"), check_bool(payload, "payload")
    q0 = np.radians(TEST2_Q0_DEG)
    if np.ndim(qf_deg) != 1 or len(qf_deg) != len(q0):
        raise ValueError(f"qf_deg needs {len(q0)} angles [deg], one per joint, got {qf_deg!r}")
    name = "test2" + _suffix(fault, payload)
    return Scenario(
        name=name, reference=Cycloid(q0, np.radians(qf_deg), tf),
        payload=paper_payload(payload, duration, payload_steps),
        fault=faults.test2_fault() if fault else faults.NoFault(),
        q0=q0, duration=duration,
        description=f"Eq. (51) cycloids to q_d(t_f) = {_degrees(qf_deg)}° at t_f = {tf:g} s, "
                    + ("Eq. (52)'s additive faults of [150, 120, 230] N·m at 2, 2, 3 s"
                       if fault else "no fault") + f", {_payload_text(payload, payload_steps)}",
        meta={"qf_deg": list(map(float, qf_deg)), "tf": tf, "robot": PUMA_NAME,
              **({"payload_steps": payload_steps} if payload_steps else {})})


def _omega_text(omega) -> str:
    """ω [rad/s] as a description says it, naming Eq. (50)'s two readings."""
    reading = {OMEGA_EQ50: " = 8/(5π)", OMEGA_EQ50_ALT: " = 8π/5"}.get(omega, "")
    return f"{omega:.6g} rad/s{reading}"


def _degrees(angles) -> str:
    return "[" + ", ".join(f"{float(a):g}" for a in angles) + "]"


def _payload_text(payload: bool, steps: int) -> str:
    """The tests' payload as a description says it (:func:`paper_payload`)."""
    if not payload:
        return "no payload"
    return "payload 10 → 2 kg, " + (f"a staircase of {steps} levels" if steps else
                                    "a linear ramp") + " over the run"


def paper_payload(payload: bool, duration: float, steps: int = 0):
    """The tests' payload over a run of ``duration`` s: none (0 kg) unless ``payload``;
    10 → 2 kg, as a linear ramp over the run (``steps`` 0, our reading of Figs. 3 and 7,
    which our copy lacks) or as a staircase of ``steps`` >= 2 equal levels, each held for
    ``duration / steps`` (the other plausible reading); ValueError for other ``steps``, or
    ``steps`` without the payload."""
    if not (isinstance(steps, (int, np.integer)) and not isinstance(steps, bool)
            and (steps == 0 or steps >= 2)):
        raise ValueError(f"payload_steps must be 0 (the ramp) or an integer >= 2 (a "
                         f"staircase), got {steps!r}")
    if not payload:
        if steps:
            raise ValueError("payload_steps shapes the payload, and this scenario has none "
                             "(test1 or test1-nofault, test2 or test2-nofault have one)")
        return faults.ConstantPayload(0.0)
    if not steps:
        return faults.RampPayload(10.0, 2.0, 0.0, duration)
    return faults.StaircasePayload(tuple(duration * np.arange(steps) / steps),
                                   tuple(np.linspace(10.0, 2.0, steps)))


test1.__test__ = False  # scenario factories, not pytest tests
test2.__test__ = False


def _check_duration(duration) -> None:
    """ValueError unless ``duration`` is a finite number > 0 (not a bool, not a string)."""
    if not (is_finite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")


def _suffix(fault: bool, payload: bool) -> str:
    if fault and payload:
        return ""
    if fault:
        return "-nopayload"
    if payload:
        return "-nofault"
    return "-nominal"


SCENARIOS = {
    f"{base}{_suffix(f, p)}": (factory, f, p)
    for base, factory in (("test1", test1), ("test2", test2))
    for f in (True, False) for p in (True, False)
}


def get_scenario(name: str, **kwargs) -> Scenario:
    """A scenario by name (``test1``, ``test1-nofault``, ``test1-nopayload``,
    ``test1-nominal`` and the same for ``test2``); ``kwargs`` go to the factory."""
    try:
        factory, fault, payload = SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None
    fixed = sorted({"fault", "payload"} & set(kwargs))
    if fixed:
        raise ValueError(f"{name!r} sets {' and '.join(fixed)} by its name: choose the scenario "
                         f"(e.g. {name.split('-')[0]}-nofault, -nopayload, -nominal) instead")
    return factory(fault=fault, payload=payload, **kwargs)


def checked_scenario(name: str, duration: float | None = None, rate: float = 1000.0,
                     kwargs: dict | None = None) -> Scenario:
    """:func:`get_scenario` ``name``, its payload ramp spanning ``duration`` s if given
    (else the scenario's own duration), built with ``kwargs`` (more keyword arguments of
    its function: ``omega`` of :func:`test1`, ``qf_deg`` and ``tf`` of :func:`test2`,
    ``payload_steps`` of either),
    checked before anything runs (what ``puma-ftc`` and the examples use): ValueError if
    the run at ``rate`` Hz is not a whole number of samples or too long
    (:func:`puma_ftc.simulate.sample_count`), or a fault lies outside it; then the message
    names the scenario without the fault (``test1-nofault``) to run instead."""
    from .simulate import sample_count  # simulate imports this module

    sized = {} if duration is None else {"duration": duration}
    scenario = get_scenario(name, **sized, **(kwargs or {}))
    sample_count(scenario.duration, rate)
    try:
        scenario.validate(scenario.duration)
        return scenario
    except ValueError as exc:
        late = [x for x in scenario.fault.onsets if scenario.duration <= x < math.inf]
        if not late or name.endswith(("-nofault", "-nominal")):
            raise
        base = name.split("-")[0]
        alt = f"{base}-nominal" if name.endswith("-nopayload") else f"{base}-nofault"
        raise ValueError(f"{exc}; a shorter run without the fault: {alt}") from None
