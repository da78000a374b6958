"""A real period doubling of the rate-state-two branch in k, against scipy's own return map.

The two-state-variable slip law (``rate-state-two``, the model file's own values: a = 0.01,
b1 = 0.012, b2 = 0.006, D2/D1 = 10, at its ``lab`` preset, V = V0 = 1 um/s, m = 0.01 kg) has a
supercritical Hopf point at k_H = 282.436 N/m (l1 = -4.6e-5); its stable cycles, which runs of the engine
settle on from 0.99 k_H (period 135.9 s) down to 0.875 k_H (194.2 s), lose stability at k_PD = 247.0257 N/m
(k_PD/k_H = 0.8746), where a multiplier passes through -1, and runs at 0.87 k_H settle on a period-2 orbit:
the period-doubling road of Gu, Rice, Ruina & Tse (1984).  The branch is continued here over
[246.5, 247.5] N/m from the period-1 cycle at 246.5 (Newton from a run: the unstable period-1 orbit).
The reference is scipy's Radau on this file's own closed form of the field (not the model file's), with
its own event on the section v = V (upward):

- at the located point, central differences of scipy's return map give a multiplier -1;
- just before it (larger k) the period-1 orbit is a fixed point of scipy's map with every multiplier
  inside the unit circle: one section value;
- just past it (smaller k) its multiplier is below -1, and from the last section point of a settling run
  of the engine (200 periods) scipy's map returns to that point after two returns and not after one:
  two section values (theta2 differs by 24 %, the return times by 6 %).

The branch of period-2 orbits switched onto there (:func:`switch_at_period_doubling`) holds fixed points
of scipy's second iterate that are not fixed points of its map, and meets the period-1 branch at the
point.  Switching again at each branch's own period doubling (slow) gives the cascade 2 -> 4 -> 8.
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granfric.cycles.continuation import continue_cycles
from granfric.cycles.cycle import settle_guess
from granfric.cycles.period_doubling import switch_at_period_doubling
from granfric.model.catalog import load_model

#: scipy's tolerance and the central-difference step (relative to each variable of the section point)
RTOL, FD_STEP = 1e-10, 1e-7
#: the engine's settling run past the period doubling, in periods
SETTLE_PERIODS = 200


def _field(q: dict):
    """The field of ``(s, v, theta1, theta2)`` (ds/dt = V - v, m dv/dt = k s - F, the slip law), its
    Jacobian, and the section event ``v = V`` crossed upward."""
    names = ("sigma", "a", "b1", "b2", "D1", "D2", "V0", "mu0", "m", "k", "V")
    sg, a, b1, b2, D1, D2, V0, mu0, m, k, V = (q[n] for n in names)

    def f(t, y):
        s, v, t1, t2 = y
        x1, x2 = v * t1 / D1, v * t2 / D2
        F = sg * (mu0 + a * np.log(v / V0) + b1 * np.log(V0 * t1 / D1) + b2 * np.log(V0 * t2 / D2))
        return [V - v, (k * s - F) / m, -x1 * np.log(x1), -x2 * np.log(x2)]

    def jac(t, y):
        _s, v, t1, t2 = y
        l1, l2 = np.log(v * t1 / D1) + 1, np.log(v * t2 / D2) + 1
        return np.array([[0.0, -1.0, 0.0, 0.0],
                         [k / m, -sg * a / (m * v), -sg * b1 / (m * t1), -sg * b2 / (m * t2)],
                         [0.0, -t1 / D1 * l1, -v / D1 * l1, 0.0],
                         [0.0, -t2 / D2 * l2, 0.0, -v / D2 * l2]])

    def section(t, y):
        return y[1] - V
    section.direction = 1.0
    section.terminal = True
    return f, jac, section


def scipy_map(q: dict, x: np.ndarray, T: float) -> tuple[np.ndarray, float]:
    """scipy's return map: from ``x = (s, theta1, theta2)`` on v = V, the next upward crossing after ``T/2``."""
    f, jac, section = _field(q)
    y0 = np.array([x[0], q["V"], x[1], x[2]])
    atol = RTOL * np.array([abs(x[0]), q["V"], q["D1"] / q["V"], q["D2"] / q["V"]])
    kw = dict(method="Radau", rtol=RTOL, atol=atol, jac=jac)
    half = solve_ivp(f, (0.0, 0.5 * T), y0, **kw)
    sol = solve_ivp(f, (0.5 * T, 2.0 * T), half.y[:, -1], events=section, **kw)
    assert sol.t_events[0].size == 1, "no return to the section"
    return np.delete(sol.y_events[0][0], 1), float(sol.t_events[0][0])


def scipy_iterate(q: dict, x: np.ndarray, T: float, n: int) -> tuple[np.ndarray, float]:
    """The ``n``-th iterate of :func:`scipy_map` and its total return time (``T``: one return's guess)."""
    total = 0.0
    for _ in range(n):
        x, t = scipy_map(q, x, T)
        total += t
    return x, total


def scipy_jacobian(q: dict, x: np.ndarray, T: float, n: int = 1) -> np.ndarray:
    """Central differences of the ``n``-th iterate at ``x`` (steps ``FD_STEP |x_i|``)."""
    J = np.empty((3, 3))
    for i in range(3):
        d = np.zeros(3)
        d[i] = FD_STEP * abs(x[i])
        J[:, i] = (scipy_iterate(q, x + d, T, n)[0] - scipy_iterate(q, x - d, T, n)[0]) / (2 * d[i])
    return J


def _values(p, k: float) -> dict:
    return dict(dict(p), k=float(k))


@pytest.fixture(scope="module")
def branch():
    """The period-1 branch over k in [246.5, 247.5] N/m (from the cycle at 246.5, toward larger k)."""
    p = load_model("rate-state-two").values("lab")
    return p, continue_cycles(p, "k", 246.5, 247.5, start="cycle", max_points=12, progress=False)


def test_the_branch_has_one_period_doubling_with_multiplier_minus_one(branch):
    _p, cont = branch
    (pd,) = cont.special("period_doubling")
    assert 246.5 < pd.value < 247.5 and pd.cycle.kind == "smooth"
    mu = pd.cycle.multipliers
    assert np.min(np.abs(mu + 1.0)) < 1e-6                                   # measured 2.1e-11
    b = cont.branches[0]
    below = [c for kb, c in zip(b.values, b.points) if kb < pd.value]
    above = [c for kb, c in zip(b.values, b.points) if kb > pd.value]
    assert below and above
    assert all(c.multipliers[0].real < -1 for c in below) and all(c.multipliers[0].real > -1 for c in above)


def test_scipy_return_map_has_the_multiplier_minus_one_at_the_located_point(branch):
    p, cont = branch
    (pd,) = cont.special("period_doubling")
    q, x = _values(p, pd.value), np.delete(pd.cycle.y0, 1)
    x1, T = scipy_map(q, x, pd.period)
    assert abs(T / pd.period - 1) < 1e-9                                     # measured 2.9e-12
    assert np.max(np.abs(x1 - x) / np.abs(x)) < 1e-9                        # measured 2.1e-11
    mu = np.linalg.eigvals(scipy_jacobian(q, x, pd.period))
    assert np.min(np.abs(mu + 1.0)) < 1e-5                                   # measured 4.2e-7 (mu = -0.99999958)


def test_scipy_shows_one_section_value_before_and_two_past_the_period_doubling(branch):
    p, cont = branch
    (pd,) = cont.special("period_doubling")
    b = cont.branches[0]
    before = min((c for kb, c in zip(b.values, b.points) if kb > pd.value + 0.2), key=lambda c: c.params["k"])
    past = max((c for kb, c in zip(b.values, b.points) if kb < pd.value - 0.2), key=lambda c: c.params["k"])
    # before: a fixed point of scipy's map, every multiplier inside the unit circle
    q, x = _values(p, before.params["k"]), np.delete(before.y0, 1)
    assert np.max(np.abs(scipy_map(q, x, before.period)[0] - x) / np.abs(x)) < 1e-8
    mu = np.linalg.eigvals(scipy_jacobian(q, x, before.period))
    assert np.max(np.abs(mu)) < 1.0 and np.min(mu.real) > -1.0          # measured -0.946059 at k = 247.2616
    # past: the multiplier below -1 ...
    q, x = _values(p, past.params["k"]), np.delete(past.y0, 1)
    mu = np.linalg.eigvals(scipy_jacobian(q, x, past.period))
    assert np.min(mu.real) < -1.0                                           # measured -1.058683 at k = 246.7671
    # ... and the run settles on two section values: the engine's last section point after a settling run
    # (the start), scipy's map from it returns to it after two returns and not after one
    z, _T = settle_guess(p.replace(k=past.params["k"]), settle=SETTLE_PERIODS * past.period)
    z1, T1 = scipy_map(q, z, past.period)
    z2, T2 = scipy_map(q, z1, past.period)
    assert np.max(np.abs(z2 - z) / np.abs(z)) < 1e-8                        # measured 1.0e-10
    assert np.max(np.abs(z1 - z) / np.abs(z)) > 0.05                        # measured 0.24 (theta2)
    assert abs(T1 - T2) > 0.02 * past.period                                 # measured 0.063


@pytest.fixture(scope="module")
def doubled(branch):
    """The branch of period-2 orbits switched onto at the period doubling, over the same range."""
    _p, cont = branch
    return switch_at_period_doubling(cont, max_points=10, progress=False)


@pytest.fixture(scope="module")
def scipy_halves(branch, doubled):
    """For the first two and the last point of the doubled branch: its section point z, scipy's P(z) and
    P(P(z)), and the two return times."""
    p, _cont = branch
    b = doubled.branches[0]
    out = []
    for c in (b.points[0], b.points[1], b.points[-1]):
        q, z = _values(p, c.params["k"]), np.delete(c.y0, 1)
        z1, T1 = scipy_map(q, z, 0.5 * c.period)
        z2, T2 = scipy_map(q, z1, 0.5 * c.period)
        out.append((c, z, z1, z2, T1, T2))
    return out


def test_the_doubled_branch_holds_period_two_orbits_of_scipys_map(doubled, scipy_halves):
    (b,) = doubled.branches
    assert b.start == "period_doubling" and all(c.stats["returns"] == 2 for c in b.points)
    splits = []
    for c, z, z1, z2, T1, T2 in scipy_halves:
        assert np.max(np.abs(z2 - z) / np.abs(z)) < 1e-9                    # measured <= 1.4e-10
        assert abs((T1 + T2) / c.period - 1) < 1e-10                         # measured <= 1.5e-11
        splits.append(abs(z1[2] - z[2]) / abs(z[2]))                         # theta2's two section values
    assert 0 < splits[0] < splits[1] < splits[2] and splits[2] > 0.05       # measured 0.087, 0.120, 0.268


def test_the_doubled_branch_meets_the_period_one_branch_at_the_period_doubling(branch, doubled, scipy_halves):
    _p, cont = branch
    (pd,) = cont.special("period_doubling")
    start = doubled.special_points[0]
    assert start.type == "period_doubling" and start.value == pd.value
    # a pitchfork of P^2: k - k_PD and T - 2 T_PD go as the square of the split; through the first two points,
    # both extrapolate to the period-1 branch's values at zero split
    (c0, z0, z10, *_), (c1, z1, z11, *_) = scipy_halves[0], scipy_halves[1]
    d0, d1 = (np.linalg.norm((a - b) / b) ** 2 for a, b in ((z10, z0), (z11, z1)))
    k0 = c0.params["k"] - d0 * (c1.params["k"] - c0.params["k"]) / (d1 - d0)
    T0 = c0.period - d0 * (c1.period - c0.period) / (d1 - d0)
    assert abs(k0 / pd.value - 1) < 1e-4             # measured -1.6e-5 (the first point is 2.6e-4 off)
    assert abs(T0 / (2 * pd.period) - 1) < 1e-4                              # measured 2.8e-5
    # the doubled orbits are stable past the period doubling (it is supercritical), as scipy's settling showed
    assert all(c.stable for c in doubled.branches[0].points)
    assert all(kb < pd.value for kb in doubled.branches[0].values)


@pytest.mark.slow  # two branches, of 2 and 4 returns
def test_the_cascade_of_period_doublings_and_a_period_four_orbit_against_scipy(branch, doubled):
    """Switching again at each branch's own period doubling: 2 -> 4 and 4 -> 8.

    Measured: k = 247.0256819, 245.0153736, 244.6462764 N/m (and, switching once more, 244.5687837 N/m: the
    ratios of successive intervals 5.447 and 4.763, decreasing; Feigenbaum's asymptotic 4.669 is not reached
    in two ratios).  Asserted: each doubling on the branch of the one before, at a smaller k, and the intervals
    between them shrinking (a cascade); the period-4 orbit against scipy's map.
    """
    p, cont = branch
    ks = [cont.special("period_doubling")[0].value]
    prev, ranges = None, ((244.9, 247.5), (244.6, 245.1))
    for n, (lo, hi) in zip((2, 4), ranges):
        src = cont if prev is None else prev
        pd = [s for s in src.special_points if s.type == "period_doubling"][-1]
        prev = switch_at_period_doubling(src, pd, lo=lo, hi=hi, max_points=60, progress=False)
        (b,) = prev.branches
        assert all(c.stats["returns"] == n for c in b.points)
        (own,) = [s for s in prev.special_points[1:] if s.type == "period_doubling"]
        assert np.min(np.abs(own.cycle.multipliers + 1)) < 1e-6
        assert own.cycle.stats["returns"] == n and pd.value > own.value
        ks.append(own.value)
        if n == 4:
            # a period-4 orbit of the branch: scipy's fourth iterate returns to it, its second does not
            c = b.points[len(b.points) // 2]
            q, z = _values(p, c.params["k"]), np.delete(c.y0, 1)
            zs, total = [z], 0.0
            for _ in range(4):
                zn, t = scipy_map(q, zs[-1], c.period / 4)
                zs.append(zn)
                total += t
            assert np.max(np.abs(zs[4] - z) / np.abs(z)) < 1e-9               # measured 1.3e-11 (k = 244.7894)
            assert np.max(np.abs(zs[2] - z) / np.abs(z)) > 0.02               # measured 0.099
            assert abs(total / c.period - 1) < 1e-10                          # measured 1.8e-12
    dk = -np.diff(ks)
    assert np.all(dk > 0)
    assert dk[0] > dk[1]                                              # measured ratio 5.447
