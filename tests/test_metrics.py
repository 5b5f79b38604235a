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
