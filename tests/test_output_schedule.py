"""mpisph.app.run.OutputSchedule: when the driver writes a snapshot (every simulated interval and/or every N steps)."""
import math

import numpy as np
import pytest

from mpisph.app.run import OutputSchedule


def test_output_schedule_by_time_survives_rounding():
    sched = OutputSchedule(every_time=0.1)
    t, times = 0.0, []
    for step in range(101):  # t += dt accumulates rounding; 0.1 * k is reached within 1e-9 of an interval
        if sched.due(t, step):
            times.append(t)
        t += 0.01
    assert len(times) == 11
    np.testing.assert_allclose(times, np.arange(11) * 0.1, atol=1e-12)


def test_output_schedule_by_steps_both_and_never():
    sched = OutputSchedule(every_steps=25)
    assert [s for s in range(101) if sched.due(s * 1e-3, s)] == [0, 25, 50, 75, 100]
    assert not sched.due(0.1, 100)  # the same step twice: once only
    both = OutputSchedule(every_time=1.0, every_steps=3)
    hits = [s for s in range(10) if both.due(0.4 * s, s)]
    assert hits == [0, 3, 5, 6, 8, 9]  # steps 0,3,6,9 and time slots entered at t = 1.2, 2.0, 3.2
    never = OutputSchedule()
    assert not any(never.due(0.1 * s, s) for s in range(50))
    resumed = OutputSchedule(every_time=0.5)
    resumed.resume(1.0, 200)
    assert not resumed.due(1.0, 200) and not resumed.due(1.4, 201) and resumed.due(1.5, 202)
    for bad in (dict(every_time=0.0), dict(every_time=math.inf), dict(every_steps=0), dict(every_steps=2.5)):
        with pytest.raises(ValueError, match="every_"):
            OutputSchedule(**bad)
