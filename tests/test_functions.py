"""Delay and noise blocks, alone and inside the master."""

import numpy as np
import pytest

from hoverfmu.cosim.master.functions import GaussianNoise, TransportDelay


def _run_block(spec, signal, step):
    block = spec.make(step, len(signal))
    return np.array([block(value) for value in signal])


def test_delay_by_whole_steps():
    t = np.arange(0, 1, 0.01)
    out = _run_block(TransportDelay(0.05), np.sin(t), 0.01)
    assert np.allclose(out[5:], np.sin(t[:-5]), atol=1e-15)
    assert np.all(out[:5] == np.sin(0.0))  # history before t = 0 is the initial value


def test_delay_between_steps_interpolates_linearly():
    t = np.arange(0, 1, 0.01)
    out = _run_block(TransportDelay(0.047), 3.0 + 2.0 * t, 0.01)  # linear input: interpolation is exact
    assert np.allclose(out[5:], 3.0 + 2.0 * (t[5:] - 0.047), atol=1e-12)
    # the first steps mix the constant history with the first samples
    assert out[0] == 3.0 and out[4] == 3.0


def test_delay_shorter_than_a_step():
    out = _run_block(TransportDelay(0.004), np.arange(5.0), 0.01)  # u_k = k
    assert np.allclose(out[1:], np.arange(1.0, 5.0) - 0.4)


def test_zero_delay_passes_through_and_negative_is_rejected():
    assert np.array_equal(_run_block(TransportDelay(0.0), np.arange(4.0), 0.1), np.arange(4.0))
    with pytest.raises(ValueError):
        TransportDelay(-0.01)


def test_noise_statistics():
    n = 200_000
    out = _run_block(GaussianNoise(1e-4, seed=3), np.full(n, 0.1), 1e-3)
    noise = out - 0.1
    # standard errors: mean sigma/sqrt(n) = 2.2e-5, variance var*sqrt(2/n) = 3.2e-7; allow 5 of them
    assert abs(noise.mean()) < 5 * 1e-2 / np.sqrt(n)
    assert abs(noise.var() - 1e-4) < 5 * 1e-4 * np.sqrt(2 / n)


def test_noise_is_reproducible_and_seed_dependent():
    a = _run_block(GaussianNoise(1e-4, seed=7), np.zeros(1000), 1e-3)
    b = _run_block(GaussianNoise(1e-4, seed=7), np.zeros(1000), 1e-3)
    c = _run_block(GaussianNoise(1e-4, seed=8), np.zeros(1000), 1e-3)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_master_delivers_the_delayed_measurement(fmu_dir):
    from hoverfmu.cosim import Scenario, run

    result, _ = run(Scenario(t_end=0.5, delay=0.047), fmu_dir)
    t, z, sensed = result.column("time"), result.column("z"), result.column("sensed")
    assert np.allclose(sensed, np.interp(t - 0.047, t, z, left=z[0]), atol=1e-15)


def test_master_noise_is_bit_identical_on_rerun(fmu_dir):
    from hoverfmu.cosim import Scenario, run

    scenario = Scenario(t_end=0.4, noise_var=1e-4, seed=11)
    first, _ = run(scenario, fmu_dir)
    second, _ = run(scenario, fmu_dir)
    assert np.array_equal(first.data, second.data)
    noise = first.column("sensed") - first.column("z")
    assert 0.5e-4 < noise.var() < 2e-4  # 201 samples of variance 1e-4


def test_squared_deviation_sensor():
    from hoverfmu.cosim.master.functions import SquaredDeviation

    assert list(_run_block(SquaredDeviation(1.0), np.array([1.0, 1.5, 0.0]), 1e-3)) == [0.0, 0.25, 1.0]


def test_lift_objective_reaches_the_external_input(fmu_dir):
    from hoverfmu.cosim import Scenario, run

    result, _ = run(Scenario(objective="lift", t_end=0.2), fmu_dir)
    expected = (result.column("lift_to_weight") - 1.0) ** 2
    assert np.allclose(result.column("sensed"), expected, rtol=0, atol=1e-15)
    assert np.allclose(result.column("J"), expected, rtol=0, atol=1e-15)
