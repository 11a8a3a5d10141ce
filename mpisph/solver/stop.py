"""Stop rules: when `Simulation.run` ends a run before its end time or step cap.

A rule is asked after a step, on every rank, on the same steps (every `every` steps of the run). Its verdict must
be the same on every rank, so that all ranks leave the loop on the same step and none waits in a collective for
another:
- a rule whose verdict is global by construction (it reads the time or the step count, which every rank shares,
  or it is itself collective, as the collision map's outcome check is) declares `collective = True`;
- any other rule (`When`, a user's function of this rank's particles) is reduced: `Simulation.run` stops when it
  says True on some rank (one reduction per asked step).

Rules combine with `|` (stop when either says so). `start(sim, diagnostic)` is called once before the first
step; `diagnostic` is the run's scene diagnostic (`mpisph.diagnostics`) or None.
"""
from __future__ import annotations

import math


class Stop:
    """The base of a stop rule: `__call__(sim) -> bool` after a step, asked every `every` steps."""

    every: int = 1
    collective: bool = False  # the verdict is the same on every rank without a reduction
    name: str = "stop rule"

    def start(self, sim, diagnostic=None) -> None:
        """Called once before the run's first step."""

    def __call__(self, sim) -> bool:
        raise NotImplementedError

    def __or__(self, other: "Stop") -> "Stop":
        return AnyOf(self, other)


class AnyOf(Stop):
    """Stop when any of `rules` says so; asked on the steps each rule asks for."""

    def __init__(self, *rules: Stop):
        self.rules = tuple(rules)
        self.every = math.gcd(*(r.every for r in rules)) if rules else 1
        self.collective = all(r.collective for r in rules)
        self.name = " | ".join(r.name for r in rules)
        self._start_step = 0
        self.fired: Stop | None = None  # the rule that stopped the run

    def start(self, sim, diagnostic=None) -> None:
        self._start_step = sim.step
        for r in self.rules:
            r.start(sim, diagnostic)

    def __call__(self, sim) -> bool:
        k = sim.step - self._start_step
        for r in self.rules:
            if k % r.every == 0 and r(sim):
                self.fired = r
                return True
        return False


class AfterSteps(Stop):
    """Stop after `n` steps of this run (counted from where `run` started: a resumed run counts anew)."""

    collective = True

    def __init__(self, n: int):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"after_steps({n!r}): allowed a whole number of steps >= 1")
        self.n = n
        self.name = f"after {n} steps"
        self._start = 0

    def start(self, sim, diagnostic=None) -> None:
        self._start = sim.step

    def __call__(self, sim) -> bool:
        return sim.step - self._start >= self.n


class AtTime(Stop):
    """Stop once the simulated time reaches `t` (s)."""

    collective = True

    def __init__(self, t: float):
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not (math.isfinite(t) and t > 0):
            raise ValueError(f"at_time({t!r}): allowed a finite time > 0 (s)")
        self.t = float(t)
        self.name = f"at t = {self.t:g} s"

    def __call__(self, sim) -> bool:
        return sim.t >= self.t * (1 - 1e-12)


class When(Stop):
    """Stop when `test(sim)` is True on some rank, asked every `every` steps. `test` sees this rank's particles
    (`sim.p`, owned rows `[:sim.p.n_local]`); `Simulation.run` reduces its verdict over the ranks."""

    def __init__(self, test, every: int = 1, name: str | None = None):
        if not callable(test):
            raise ValueError(f"when({test!r}): allowed a function sim -> bool")
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ValueError(f"when(..., every={every!r}): allowed a whole number of steps >= 1")
        self.test, self.every = test, every
        self.name = name or getattr(test, "__name__", "when")

    def __call__(self, sim) -> bool:
        return bool(self.test(sim))


class BounceRule(Stop):
    """The base of the rules that read a `bounce` diagnostic (the scene's [diagnostics] kind = "bounce"): asked
    every `every` steps; collective (the diagnostic reduces its pending sums), so every rank gets the same
    answer. `needs` says what the rule reads of it, for the error when the scene has none."""

    collective = True
    needs = ""

    def __init__(self, name: str, every: int):
        self.name, self.every = name, int(every)
        self._diag = None

    def start(self, sim, diagnostic=None) -> None:
        if diagnostic is None or not hasattr(diagnostic, "contact_times"):
            from ..errors import ConfigError
            raise ConfigError(f"stop rule {self.name!r}: needs diagnostics.kind = 'bounce' ({self.needs})")
        self._diag = diagnostic


class Separated(BounceRule):
    """Stop once the bodies of a `bounce` diagnostic have separated and stayed apart for `hold` times their
    contact duration (the restitution e is then final: free bodies keep their velocity)."""

    needs = "its contact times say when the bodies separate"

    def __init__(self, hold: float = 0.1, every: int = 32):
        if not (isinstance(hold, (int, float)) and math.isfinite(hold) and hold >= 0):
            raise ValueError(f"separated(hold={hold!r}): allowed a finite number >= 0 (of the contact duration)")
        super().__init__("separated", every)
        self.hold = float(hold)

    def __call__(self, sim) -> bool:
        start, end = self._diag.contact_times(sim)
        return end is not None and sim.t - end >= self.hold * (end - start)


class Recaptured(BounceRule):
    """Stop once a `bounce` diagnostic's relative velocity, positive after the rebound, is back at <= 0 while the
    bodies still touch: an attraction between them (the contact's surface attraction) has turned the rebound back,
    and the pair has stuck."""

    needs = "its relative velocity says when a rebound turns back"

    def __init__(self, every: int = 32):
        super().__init__("recaptured", every)

    def __call__(self, sim) -> bool:
        start, end = self._diag.contact_times(sim)
        vn = self._diag.series()["v_normal_m_s"]
        return start is not None and end is None and len(vn) > 0 and vn.max() > 0.0 and vn[-1] <= 0.0


def after_steps(n: int) -> Stop:
    """Stop after `n` steps of this run."""
    return AfterSteps(n)


def at_time(t: float) -> Stop:
    """Stop at simulated time `t` (s)."""
    return AtTime(t)


def recaptured(every: int = 32) -> Stop:
    """Stop once the bounce diagnostic's rebound has been turned back in contact (the bodies stuck)."""
    return Recaptured(every)


def when(test, every: int = 1, name: str | None = None) -> Stop:
    """Stop when `test(sim)` is True on some rank (asked every `every` steps)."""
    return When(test, every, name)


def separated(hold: float = 0.1, every: int = 32) -> Stop:
    """Stop once the bounce diagnostic's bodies have separated for `hold` contact durations."""
    return Separated(hold, every)
