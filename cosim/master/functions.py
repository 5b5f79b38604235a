"""Function blocks that act on a connection: transport delay and measurement noise.

A connection carries the source output sampled at each communication point
t_k = k*h.  A block is specified by a small frozen dataclass (part of the
system description) and instantiated for a run with :meth:`make`, which
returns a callable taking the sample u_k and returning the value passed on.
Blocks on one connection apply in the order listed.

The delay and noise algorithms live in ``fmus/common/blocks.py``, shared with
the TransportDelay and GaussianNoise FMUs that ``hoverfmu export-ssp`` puts
in an exported system, so both mean the same thing.
"""

from dataclasses import dataclass
from math import isfinite

from hoverfmu.fmus.common.blocks import commit_sample, delayed_value, noise_samples


@dataclass(frozen=True)
class TransportDelay:
    """Output u(t - delay), with u linear between samples and u(t < 0) = u(0).

    Semantics: at t_k the block returns the source signal at t_k - delay,
    linearly interpolated between the two neighbouring communication points
    when the delay is not a multiple of the step.  Before t = 0 the history is
    the initial value u(0) (the first sample), as in the reference solver.

    Parameters
    ----------
    delay : float
        Transport delay, s (>= 0).
    """

    delay: float

    def __post_init__(self):
        if not (isfinite(self.delay) and self.delay >= 0.0):
            raise ValueError(f"delay must be finite and >= 0 s, got {self.delay!r}")

    def make(self, step, n_steps):
        return DelayBlock(self.delay, step)


class DelayBlock:
    """Runtime state of a :class:`TransportDelay`: the k-th call is the sample at t_k = k*step (s)."""

    def __init__(self, delay, step):
        self.delay = delay
        self.step = step
        self.samples = []
        self.count = 0

    def __call__(self, value):
        t = self.count * self.step
        delayed = delayed_value(self.samples, t, value, self.delay)
        commit_sample(self.samples, t, value, self.delay)
        self.count += 1
        return delayed


@dataclass(frozen=True)
class GaussianNoise:
    """Additive zero-mean Gaussian noise of a given variance, one draw per communication step.

    The samples are :func:`hoverfmu.fmus.common.blocks.noise_samples` (Box-Muller on
    Python's seeded Mersenne Twister, the same in the GaussianNoise FMU),
    drawn for the whole run when it starts, so a rerun with the same seed,
    step and length is bit-identical.

    Parameters
    ----------
    variance : float
        Noise variance in the signal's unit squared (the paper: 1e-4 m^2 on z).
    seed : int
        Seed of the generator.
    """

    variance: float
    seed: int = 0

    def __post_init__(self):
        if not (isfinite(self.variance) and self.variance >= 0.0):
            raise ValueError(f"noise variance must be finite and >= 0, got {self.variance!r}")

    def make(self, step, n_steps):
        return NoiseSource(noise_samples(self.variance, self.seed, n_steps + 1))


class NoiseSource:
    """Runtime state of a :class:`GaussianNoise`: adds the k-th pre-drawn sample at step k."""

    def __init__(self, samples):
        self.samples = samples
        self.count = 0

    def __call__(self, value):
        noisy = value + self.samples[self.count]
        self.count += 1
        return noisy


@dataclass(frozen=True)
class SquaredDeviation:
    """A sensor block: u -> (u - target)^2, e.g. J = (L/(m g) - 1)^2 from the lift-to-weight ratio."""

    target: float = 1.0

    def make(self, step, n_steps):
        target = self.target
        return lambda value: (value - target) ** 2
