"""Adaptive communication step: a tolerance instead of a step (docs/master.md, *A tolerance instead of a step*).

:class:`StepControl` says how the master chooses each communication step: the tolerance, the error estimate,
the order of the input extrapolation, the smallest and the largest step.  :class:`InputExtrapolation` holds the
past values of every continuous Float connection and sets, for the step ahead, the mean over the step of the
polynomial through the last ``order + 1`` communication points: an FMU holds its inputs over a step, and the
mean is the held value that makes the hold second-order accurate (order 1 and 2; order 0 is today's hold).

The two estimates:

* ``"extrapolation"``: at t_k + h, the difference between the value each connection's source actually has and
  the one its polynomial predicted, relative to the largest magnitude the source has had in the run.  It costs
  nothing (no step is repeated); a step is never rejected, the next one is shorter.
* ``"doubling"``: the step over h from saved FMU states (fmi2GetFMUstate / fmi3GetFMUState), then again as two
  steps of h/2; the difference of the coupling signals (connection sources), relative to their largest
  magnitude, per unit step (times t_end / h), so that the errors of all steps add up to about the tolerance.
  A step whose error exceeds it is rejected and done again shorter.  Three FMU steps per accepted one; needs
  every FMU to get and set its state.

Each next step is h * min(fac_max, max(fac_min, safety * (1 / err)^(1/q))), q the power of h the estimate
grows with (``order + 1`` for the extrapolation, 2 for doubling, whose method is second order with the mean
held), within [min_step, max_step] and landing on every point of the recorded grid.  An FMU whose own
integration is first order in the communication step (tests/third_party's Oscillator) makes the doubling
estimate grow as h instead: it is then a third of the halves' error and the step settles more slowly (still where
the estimate meets the tolerance; measured errors 0.3 to 1.2 times it: docs/master.md, *A tolerance instead of a
step*).
"""

from collections.abc import Callable
from dataclasses import dataclass
from math import ceil, isfinite
from typing import Any

from hoverfmu.fmus.errors import InputError

ESTIMATES = ("extrapolation", "doubling")
SAFETY, FAC_MIN, FAC_MAX = 0.9, 0.2, 2.0
"""The step formula's safety factor and the bounds of the factor a step may change by (Hairer, Norsett and
Wanner, Solving Ordinary Differential Equations I, section II.4)."""
LANDING_SLACK = 1 - 1e-12
"""A step within this factor of the step asked for counts as that step (landing on the grid, keeping h)."""
ON_GRID = 1e-9
"""A time within this fraction of the grid's step of a grid point is on it."""
RESIDUAL_FLOOR = 1e-12
"""The smallest magnitude the extrapolation's residual is relative to (a source that stays at 0)."""
FLOATS = ("Float64", "Float32")


class ToleranceError(InputError):
    """An adaptive step that cannot run as asked (a tolerance not positive and finite, a rollback-based estimate
    on an FMU that cannot get and set its state, ...); the message is one line."""


def check_tolerance(tolerance):
    """``tolerance`` as a float, or a :class:`ToleranceError` unless it is a positive finite number."""
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not isfinite(tolerance) \
            or tolerance <= 0:
        raise ToleranceError(f"tolerance must be a positive finite number, got {tolerance!r}")
    return float(tolerance)


@dataclass(frozen=True)
class StepControl:
    """How the adaptive master chooses its communication steps.

    ``tolerance``: the relative error asked for (of the inputs' step means, or of the outputs: module
    docstring).  ``estimate``: "extrapolation" or "doubling".  ``order``: the input extrapolation's polynomial
    order, 0 to 2.  ``min_step``, ``max_step``, ``initial_step`` (s): None for the recorded grid's step / 10^4,
    the grid's step, and the grid's step / 100.  ``held``: components whose inputs are set as they are, not
    extrapolated: an FMU that extrapolates its inputs over the step itself (hoverfmu's controllers with
    ``extrapolate`` true), which a mean in place of the value at t_k would shift by h/2.  ``derivatives``: use
    the FMUs' output derivatives (:func:`output_derivative_order`) for the connections whose source gives them:
    the target's input set to the value at t_k with the source's first derivative as its input derivative where
    the target can interpolate (:func:`interpolates`; FMI 2.0 only), else the mean over the step of the source's
    Taylor polynomial (order 2 without a second derivative: the Hermite parabola through the last point).  Off by
    default: on the tau wiring they cost more than they save (docs/master.md, *A tolerance instead of a step*).
    ``variable_orders``: a function of a slave that gives, for an FMU whose exporter says so variable by variable,
    {variable name: the highest derivative it gives (an output) or follows (an input)}, else None (the FMU's
    maxOutputDerivativeOrder and canInterpolateInputs then hold for all its variables); the ``hover`` layer
    passes hoverfmu's variable tables (:func:`hoverfmu.cosim.hover.fmu_store.variable_orders`).
    """

    tolerance: float
    estimate: str = "extrapolation"
    order: int = 1
    min_step: float | None = None
    max_step: float | None = None
    initial_step: float | None = None
    held: tuple = ()
    derivatives: bool = False
    variable_orders: Callable[[Any], dict | None] | None = None

    def __post_init__(self):
        object.__setattr__(self, "tolerance", check_tolerance(self.tolerance))
        if self.estimate not in ESTIMATES:
            raise ToleranceError(f"unknown error estimate {self.estimate!r}; choose one of {', '.join(ESTIMATES)}")
        if isinstance(self.order, bool) or self.order not in (0, 1, 2):
            raise ToleranceError(f"the input extrapolation's order must be 0, 1 or 2, got {self.order!r}")
        if not isinstance(self.derivatives, bool):
            raise ToleranceError(f"derivatives must be true or false, got {self.derivatives!r}")
        if self.derivatives and self.order == 0:
            raise ToleranceError("the output derivatives replace the extrapolation's past points: they need an "
                                 "order of 1 or 2")
        if self.estimate == "extrapolation" and self.order == 0:
            raise ToleranceError("the extrapolation estimate needs an order of 1 or 2 (order 0 predicts nothing)")
        for name in ("min_step", "max_step", "initial_step"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                      or not isfinite(value) or value <= 0):
                raise ToleranceError(f"{name} must be a positive finite number of seconds, got {value!r}")
        if self.min_step is not None and self.max_step is not None and self.min_step > self.max_step:
            raise ToleranceError(f"min_step ({self.min_step!r} s) exceeds max_step ({self.max_step!r} s)")

    @property
    def power(self):
        """q: the power of h the error estimate grows with (the step formula's exponent is 1/q)."""
        return self.order + 1 if self.estimate == "extrapolation" else 2

    def limits(self, grid_step, t_end):
        """(min_step, max_step, first step) in s for a run recorded every ``grid_step`` s up to ``t_end``."""
        largest = min(self.max_step or grid_step, grid_step)
        smallest = min(self.min_step or grid_step * 1e-4, largest)
        first = min(max(self.initial_step or grid_step / 100, smallest), largest)
        return smallest, largest, first

    def next_step(self, h, error):
        """The step after one of ``h`` s whose scaled error estimate was ``error`` (1: the tolerance)."""
        if error <= 0 or not isfinite(error):
            factor = FAC_MAX if error <= 0 else FAC_MIN
        else:
            factor = min(FAC_MAX, max(FAC_MIN, SAFETY * error ** (-1.0 / self.power)))
        return h * factor


def landing_step(h, t, next_point):
    """A step of at most ``h`` from ``t`` that lands on ``next_point`` in equal steps (none left a sliver)."""
    remaining = next_point - t
    return remaining / max(1, ceil(remaining / h * LANDING_SLACK))


class StepStatistics:
    """What the adaptive loop counts: accepted communication steps, rejected ones, the smallest and largest."""

    def __init__(self, estimate):
        self.estimate, self.accepted, self.rejected, self.smallest, self.largest = estimate, 0, 0, float("inf"), 0.0

    def accept(self, h):
        self.accepted += 1
        self.smallest, self.largest = min(self.smallest, h), max(self.largest, h)

    def as_dict(self):
        """The summary.json entries (steps in s; None before a first step)."""
        return {"communication_steps": self.accepted, "rejected_steps": self.rejected,
                "smallest_step_s": float(self.smallest) if self.accepted else None,
                "largest_step_s": float(self.largest) if self.accepted else None,
                "error_estimate": self.estimate}


def carries_scalars_plainly(link):
    """True when a link of the algorithm (hoverfmu.cosim.master.algorithm) passes scalars through no block:
    its sources, one per connection, are then the values its targets get."""
    return not any(link.blocks) and all(size == 1 for size in link.target_sizes)


def _co_simulation(slave):
    return getattr(getattr(slave, "calls", None), "interface", None) == "coSimulation" \
        and slave.description.coSimulation is not None


def _variable_orders(slave, orders):
    return None if orders is None else orders(slave)


def output_derivative_order(slave, name, orders=None):
    """The highest time derivative of output ``name`` a Co-Simulation slave gives at a communication point:
    its maxOutputDerivativeOrder (FMI 2.0 and 3.0 declare one for every output), no more than ``orders``
    (:attr:`StepControl.variable_orders`) gives for that output; 0 for a Model Exchange slave."""
    if not _co_simulation(slave):
        return 0
    declared = slave.description.coSimulation.maxOutputDerivativeOrder or 0
    table = _variable_orders(slave, orders)
    return declared if table is None else min(declared, table.get(name, 0))


def interpolates(slave, name, orders=None):
    """Whether input ``name`` of a slave follows the first derivative set by fmi2SetRealInputDerivatives over
    the next step: an FMI 2.0 Co-Simulation FMU with canInterpolateInputs (and where ``orders`` gives the FMU's
    variables, an input it gives so; FMI 3.0 has no input derivatives)."""
    if not _co_simulation(slave) or slave.fmi != 2 or not slave.description.coSimulation.canInterpolateInputs:
        return False
    table = _variable_orders(slave, orders)
    return table is None or table.get(name, 0) >= 1


class _Extrapolated:
    """One group of extrapolated connections: the row indices of their sources and the set of the target;
    ``set_rates`` the input derivatives' set of its interpolated connections (or None), ``rate_from`` the
    index into the derivatives read of each value it sets."""

    def __init__(self, sources, set_means, means):
        self.sources, self.set_means, self.means = sources, set_means, means
        self.set_rates, self.rates, self.rate_from = None, None, []


class InputExtrapolation:
    """The held inputs of every continuous Float connection without a block, extrapolated over each step.

    ``links`` are the algorithm's (hoverfmu.cosim.master.algorithm), ``slaves`` {name: slave}, ``row`` the row
    of values, ``order`` 0 to 2, ``held`` the components whose inputs are set as they are.  :meth:`record`
    after each exchange at t, :meth:`hold` before the step over h
    (after the exchange, whose plain sets it overrides), :meth:`residual` at the point after.
    """

    def __init__(self, links, slaves, row, order, held=(), derivatives=False, orders=None):
        import ctypes

        self.order, self._row, self.groups, self._orders = order, row, [], orders
        derived = []  # per extrapolated connection: (link, its position), for the derivatives below
        for link in links:
            target = slaves[link.target]
            # arrays and blocks are held over the step, as in a fixed one
            if link.type not in FLOATS or not carries_scalars_plainly(link):
                continue
            if any(type_ not in FLOATS for type_ in link.source_types):
                continue
            if any(getattr(target.variable(n), "variability", "continuous") != "continuous"
                   for n in link.target_names):
                continue
            positions = range(len(link.sources))
            if link.target in held:  # set as they are; with derivatives, those it interpolates get theirs too
                positions = [j for j in positions if derivatives
                             and interpolates(target, link.target_names[j], orders)
                             and output_derivative_order(slaves[link.source], link.source_names[j], orders) >= 1]
                if not positions:
                    continue
            names = [link.target_names[j] for j in positions]
            means = (ctypes.c_double * len(names))()
            set_means = target.prepared_exchange("set", names, link.type, means, 0)
            self.groups.append(_Extrapolated([link.sources[j] for j in positions], set_means, means))
            derived += [(link, j) for j in positions]
        self.indices = [i for g in self.groups for i in g.sources]
        self._derivatives(derived if derivatives else [], slaves)
        self.times, self.values = [], []  # the last order + 1 points (oldest first), values as lists
        self.largest = [0.0] * len(self.indices)
        self._predicted = None

    def _derivatives(self, connections, slaves):
        """The calls of the output derivatives and input derivatives of ``connections`` [(link, position)], one
        per extrapolated source: ``first`` and ``second`` index the derivatives read (``rates``; -1: none),
        ``interpolated`` whether the target follows the first one."""
        import ctypes

        wanted = {}  # source component -> [(output, order)], each once
        n = len(connections)
        self.first, self.second, self.interpolated = [-1] * n, [-1] * n, [False] * n
        for i, (link, j) in enumerate(connections):
            source, name = slaves[link.source], link.source_names[j]
            highest = min(output_derivative_order(source, name, self._orders), self.order)
            for order in range(1, highest + 1):
                pairs = wanted.setdefault(link.source, [])
                if (name, order) not in pairs:
                    pairs.append((name, order))
        place, start = {}, 0
        for component, pairs in wanted.items():
            for k, pair in enumerate(pairs):
                place[component, pair] = start + k
            start += len(pairs)
        self.rates = (ctypes.c_double * max(start, 1))()
        self.gets, offset = [], 0
        for component, pairs in wanted.items():
            values = (ctypes.c_double * len(pairs)).from_buffer(self.rates, 8 * offset)
            self.gets.append(slaves[component].prepared_derivatives("get", [n for n, _ in pairs],
                                                                    [o for _, o in pairs], values))
            offset += len(pairs)
        for i, (link, j) in enumerate(connections):
            name = link.source_names[j]
            self.first[i] = place.get((link.source, (name, 1)), -1)
            self.second[i] = place.get((link.source, (name, 2)), -1)
            self.interpolated[i] = self.first[i] >= 0 and interpolates(slaves[link.target], link.target_names[j],
                                                                       self._orders)
        self.derived = [i for i in range(n) if self.first[i] >= 0]
        if not connections:
            return
        start = 0
        for group in self.groups:
            members = range(start, start + len(group.sources))
            start += len(group.sources)
            names = [connections[i][0].target_names[connections[i][1]] for i in members if self.interpolated[i]]
            if not names:
                continue
            group.rate_from = [self.first[i] for i in members if self.interpolated[i]]
            group.rates = (ctypes.c_double * len(names))()
            target = slaves[connections[members[0]][0].target]
            group.set_rates = target.prepared_derivatives("set", names, [1] * len(names), group.rates)

    def current(self):
        row = self._row
        return [row[i] for i in self.indices]

    def record(self, t):
        """Keep the sources' values at the communication point t (s)."""
        values = self.current()
        self.largest = [max(m, abs(v)) for m, v in zip(self.largest, values)]
        self.times.append(t)
        self.values.append(values)
        if len(self.times) > self.order + 1:
            del self.times[0], self.values[0]

    def snapshot(self):
        return list(self.times), list(self.values), list(self.largest)

    def restore(self, snapshot):
        times, values, largest = snapshot
        self.times, self.values, self.largest = list(times), list(values), list(largest)

    def _mean_and_end(self, h):
        """([mean over [t, t + h]], [value at t + h]) of the polynomials through the kept points (Newton's form;
        plain floats: a few values, where numpy's per-call cost would be most of the step's)."""
        u = self.values[-1]
        if len(self.times) < 2:
            return u, u
        c, b = self.times[-1], self.times[-2]
        d1 = [(x - y) / (c - b) for x, y in zip(u, self.values[-2])]
        if len(self.times) < 3:
            return [x + d * (h / 2) for x, d in zip(u, d1)], [x + d * h for x, d in zip(u, d1)]
        a = self.times[-3]
        d2 = [(d - (y - w) / (b - a)) / (c - a) for d, y, w in zip(d1, self.values[-2], self.values[-3])]
        m1, m2, e2 = h / 2, h * h / 3 + (c - b) * h / 2, h * (h + c - b)
        return ([x + d * m1 + dd * m2 for x, d, dd in zip(u, d1, d2)],
                [x + d * h + dd * e2 for x, d, dd in zip(u, d1, d2)])

    def _with_derivatives(self, h, mean, end):
        """(mean, end) with the derived connections' from the sources' derivatives at the last point: the Taylor
        polynomial u + d1 s + c s^2 (c: half the second derivative, with order 2 and none the parabola through
        the point before, else 0); an interpolated target's input is u + d1 s, its value at t_k is set."""
        mean, end, rates, u = list(mean), list(end), self.rates, self.values[-1]
        two = self.order == 2 and len(self.times) > 1
        dt = self.times[-1] - self.times[-2] if two else 0.0
        for i in self.derived:
            x, d1, second = u[i], rates[self.first[i]], self.second[i]
            c = 0.0 if self.order < 2 else rates[second] / 2 if second >= 0 else \
                (self.values[-2][i] - x + d1 * dt) / (dt * dt) if two else 0.0
            if self.interpolated[i]:
                mean[i], end[i] = x, x + d1 * h
            else:
                mean[i], end[i] = x + d1 * (h / 2) + c * (h * h / 3), x + d1 * h + c * (h * h)
        return mean, end

    def hold(self, h):
        """Set every extrapolated input to its polynomial's mean over the step of h s from the last point (with
        derivatives: :meth:`_with_derivatives`, then the interpolated inputs' derivatives)."""
        if not self.groups:
            self._predicted = None
            return
        for get in self.gets:
            get()
        mean, self._predicted = self._mean_and_end(h)
        if self.derived:
            mean, self._predicted = self._with_derivatives(h, mean, self._predicted)
        start = 0
        for group in self.groups:
            n = len(group.sources)
            group.means[:] = mean[start:start + n]
            group.set_means()
            start += n
        rates = self.rates
        for group in self.groups:
            if group.set_rates is not None:
                group.rates[:] = [rates[k] for k in group.rate_from]
                group.set_rates()

    def residual(self, floor=RESIDUAL_FLOOR):
        """max |actual - predicted| / max|source| over the connections, at the point after :meth:`hold`'s step."""
        if self._predicted is None or not self.indices:
            return 0.0
        return max(abs(x - p) / max(m, abs(x), floor)
                   for x, p, m in zip(self.current(), self._predicted, self.largest))
