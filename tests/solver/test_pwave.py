"""Plane P-wave in an elastic bar (docs/PHYSICS.md, check 3): speed sqrt((K + 2 mu (1 - 1/d)) / rho), 2D and 3D.

Method. A bar of 2 particle rows (2 x 2 in 3D; one body per row, the lattice of one body is centred and has an
odd number of rows) along x lies between free-slip adhesive mirror walls (symmetry planes) on its lateral faces, 1 dx from the rows'
planes, so the lateral images continue the lattice (2 rows suffice for the support 2.6 dx) and the motion is uniaxial strain, as in a plane wave in an unbounded
solid (a bar with free sides would carry the slower bar wave sqrt(E/rho)). At t = 0 the bar is at rest and
unstrained except for a Gaussian velocity pulse v_x = A exp(-(x/w)^2), A = 1e-3 c_P (strain 5e-4); it splits
into two halves of amplitude A/2 running in +x and -x. The column-mean v_x is recorded every step at two
stations x1 = 2w and x2 = 8w; the peak time at each station is refined by a parabola through the largest sample
and its neighbours; c = (x2 - x1) / (t2 - t1). The bar ends are far enough that no reflection reaches x2 before
the peak has passed (right end at x2 + 3w; left end at about -4.5w, so the reflected left half arrives later).
"""
import numpy as np
import pytest
from solver_helpers import make_sim, p_wave_speed

DX = 1.0e-3  # m


def pulse_run(dim, w, integrator):
    x1, x2 = 2 * w, 8 * w  # stations, in DX
    left, right = -2 * int(2.25 * w), 11 * w  # left + right even: lattice points on integer multiples of DX
    size = [(right - left) * DX] + [1.5 * DX] * (dim - 1)  # one row thick
    rows = [[y] for y in (-0.5, 0.5)] if dim == 2 else [[y, z] for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    bars = [{"name": f"bar{i}", "shape": "rectangle" if dim == 2 else "box", "material": "el", "spacing": DX,
             "size": size, "center": [0.5 * (left + right) * DX] + [c * DX for c in yz]}
            for i, yz in enumerate(rows)]
    walls = []
    for axis in "yz"[:dim - 1]:
        # symmetry planes of an infinite bar: adhesive mirrors, which carry the bar's tension as its mirror
        # image would (a non-adhesive target lets the stretched half of the pulse pull away from it)
        walls += [{"axis": axis, "position": -1.0 * DX, "side": "below", "adhesion": True},
                  {"axis": axis, "position": 1.0 * DX, "side": "above", "adhesion": True}]
    sim = make_sim(dim, bars, walls=walls, numerics={"integrator": integrator})
    c = p_wave_speed(dim)
    amp = 1e-3 * c
    sim.p.v[:, 0] = amp * np.exp(-(sim.p.x[:, 0] / (w * DX)) ** 2)
    cols = [np.nonzero(np.abs(sim.p.x[:, 0] - s * DX) < 0.25 * DX)[0] for s in (x1, x2)]
    gids = [sim.p.gid[cc].copy() for cc in cols]
    t = [0.0]
    series = [[sim.p.v[cc, 0].mean()] for cc in cols]
    while sim.t < (x2 + 2.5 * w) * DX / c:
        sim.advance()
        t.append(sim.t)
        for s, cc in zip(series, cols):
            s.append(sim.p.v[cc, 0].mean())
    for cc, g in zip(cols, gids):
        assert (sim.p.gid[cc] == g).all()  # serial runs keep the row order: the stations are the same particles
    t = np.array(t)
    arrivals, peaks = [], []
    for s in series:
        s = np.array(s)
        k = int(np.argmax(s))
        a2, a1, _ = np.polyfit(t[k - 1:k + 2] - t[k], s[k - 1:k + 2], 2)
        arrivals.append(t[k] - a1 / (2 * a2))
        peaks.append(s.max() / amp)
    speed = (x2 - x1) * DX / (arrivals[1] - arrivals[0])
    lateral = np.abs(sim.p.v[:, 1:]).max() / amp
    return speed / c, peaks, lateral


@pytest.mark.parametrize("dim, w, integrator", [(2, 8, "predictor_corrector"), (2, 8, "leapfrog"),
                                                (3, 10, "predictor_corrector")])
def test_p_wave_speed(dim, w, integrator):
    ratio, peaks, lateral = pulse_run(dim, w, integrator)
    # The pulse travels at the lattice's group velocity: the uncorrected SPH gradient of a plane wave has the
    # symbol D(k) with D(k)/k -> M_xx = 1.011 (2D) / 0.993 (3D) for h = 1.3 dx, and dispersion lowers the group
    # velocity of a pulse of width w = 8-10 dx by ~1 % more (measured ratios 0.990 (2D), 0.98 (3D)). 3 % covers it.
    assert abs(ratio - 1.0) < 0.03
    # each half carries A/2; dispersion lowers the peak by ~2 % by x2 (measured 0.491 in 2D); an unstable
    # integrator grows it (the former leapfrog reached 0.97)
    assert 0.45 < peaks[0] < 0.51 and 0.45 < peaks[1] < 0.51
    # the mirror walls keep the motion uniaxial: lateral velocities stay at round-off
    assert lateral < 1e-9
