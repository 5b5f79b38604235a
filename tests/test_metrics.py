"""Summary metrics on signals with known answers."""

import numpy as np
import pytest

from hoverfmu.cosim.hover.metrics import flap_amplitude, step_metrics


def test_step_metrics_of_a_second_order_response():
    # unit step of wn^2/(s^2 + 2 zeta wn s + wn^2): overshoot exp(-zeta pi / sqrt(1 - zeta^2))
    zeta, wn = 0.3, 4.0
    t = np.linspace(0, 20, 200_001)
    wd = wn * np.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    overshoot, settling = step_metrics(t, y)
    assert overshoot == pytest.approx(100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)), rel=1e-4)
    assert 2.5 < settling < 4.0 / (zeta * wn) * 1.1  # the 2 % envelope bound 4/(zeta wn) = 3.33 s


def test_flap_amplitude_of_a_drifting_sine():
    f = 26.3
    t = np.arange(0, 2, 1e-4)
    phi = 1.07 * np.sin(2 * np.pi * f * t) + 0.01 * t  # a slow drift does not change the amplitude much
    assert flap_amplitude(t, phi, f) == pytest.approx(1.07, abs=2e-3)
    assert np.isnan(flap_amplitude(t[:100], phi[:100], f))  # shorter than 20 cycles
    assert np.isnan(flap_amplitude(t[::100], phi[::100], f))  # 10 ms samples cannot resolve 38 ms cycles


def test_cycle_mean_removes_the_flapping_ripple():
    from hoverfmu.cosim.hover.metrics import cycle_mean

    f = 26.3
    t = np.arange(0, 1, 1e-4)
    mean = cycle_mean(t, 1.0 + np.sin(2 * np.pi * 2 * f * t), f)  # lift ripple at twice the flapping rate
    inside = slice(200, -200)  # away from the ends, where the window covers only part of a cycle
    # the 380-sample window spans 0.9994 of a period: the ripple leaves < 1e-3 / (2 pi * 0.9994) ~ 2e-4
    assert np.allclose(mean[inside], 1.0, atol=1e-3)
    assert len(cycle_mean(t[:10], np.ones(10), f)) == 10  # shorter than a cycle


# --- step_metrics against python-control's step_info, the definitions it replaces -------------

def _step_info(t, y):
    import control

    with np.errstate(divide="ignore", invalid="ignore"):  # a zero final value divides by zero in both
        info = control.step_info(y, t, SettlingTimeThreshold=0.02)
    return info["Overshoot"], info["SettlingTime"]


def _same(ours, theirs):
    """Both metrics equal, NaN matching NaN."""
    return all(a == b or (np.isnan(a) and np.isnan(b)) for a, b in zip(ours, theirs))


def _second_order_responses(count, seed=0):
    """Seeded random step responses: under- and overdamped, either sign, offsets, some noisy or short."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        zeta, wn = rng.uniform(0.02, 2.0), rng.uniform(0.3, 30.0)
        gain, offset = rng.choice([-1, 1]) * rng.uniform(0.01, 10.0), rng.normal(0.0, 0.5)
        t = np.linspace(0.0, rng.uniform(0.5, 15.0) / (zeta * wn), int(rng.integers(3, 5000)))
        if zeta < 1.0:
            wd = wn * np.sqrt(1 - zeta**2)
            shape = np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
        else:  # two real poles (zeta = 1 stays clear: the draw is continuous)
            r1, r2 = -wn * (zeta - np.sqrt(zeta**2 - 1)), -wn * (zeta + np.sqrt(zeta**2 - 1))
            shape = (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1)
        y = offset + gain * (1 - shape)
        if rng.random() < 0.3:
            y = y + rng.normal(0.0, 0.01 * abs(gain), len(t))
        yield t, y


def _edge_cases():
    t = np.linspace(0.0, 1.0, 11)
    # at the band's edges: 1.02 and 0.98 fall just outside it in floating point, 1.0199999 inside
    band = np.array([0.0, 1.02, 0.98, 1.0199999, 1.0, 1.02, 1.0, 1.0, 1.0, 1.0, 1.0])
    with_nan = np.linspace(0.0, 1.0, 11)
    with_nan[4] = np.nan
    with_inf = np.linspace(0.0, 1.0, 11)
    with_inf[3] = np.inf
    yield t, np.ones(11)                                 # constant: settled from the start, no overshoot
    yield t, band
    yield t, -band                                       # a negative final value
    yield t, with_nan                                    # NaN inside: never outside the band, overshoot 0
    yield t, np.array([0.0, 1.5, np.nan, 1.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])  # ... even past a peak
    yield t, with_inf
    yield t, np.append(np.linspace(0, 1, 10), np.nan)    # NaN final value: both NaN
    yield t, np.append(np.linspace(0, 1, 10), np.inf)    # infinite final value: both NaN
    yield t, np.append(np.linspace(1, 0.5, 10), 0.0)     # zero final value
    yield t, np.zeros(11)
    yield t, np.linspace(0.0, 1.0, 11)                   # monotone: no overshoot
    yield t[:3], np.array([0.0, 2.0, 1.0])               # the shortest trace summarize measures
    yield t, 1e-300 * np.sin(t) + 1e-300                 # tiny values


def _stored_responses():
    from hoverfmu.cosim.hover.results import read_trace
    from hoverfmu.cosim.verification.traces import TRACES_DIR

    for path in sorted(TRACES_DIR.glob("*/*_ref.csv")):
        columns, data = read_trace(path)
        for name in ("z", "w"):
            yield path.stem, data[:, 0], data[:, columns.index(name)]


def test_step_metrics_equal_python_controls_step_info():
    # The same numpy operations on the same samples: equal to the last bit, so compared with ==.
    cases = [("second order", t, y) for t, y in _second_order_responses(300)]
    cases += [("edge case", t, y) for t, y in _edge_cases()]
    stored = list(_stored_responses())
    assert len(stored) >= 30  # every stored trace, z and w
    cases += stored
    for name, t, y in cases:
        ours = step_metrics(t, y)
        assert _same(ours, _step_info(t, y)), (name, ours, _step_info(t, y))
        assert _same(step_metrics(t, -y), _step_info(t, -y)), name
