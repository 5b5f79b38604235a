"""Fixed-step algorithm: what happens at one communication point.

At t_k, for each component in evaluation order: set the inputs that come from
components already evaluated, then read its outputs.  Then set the feedback
inputs (from components evaluated later), record, and step every component
from t_k to t_k + h.  Each source is read with one ``fmi2GetReal`` and each
(source, target) pair written with one ``fmi2SetReal`` per step.

All values of a communication point live in one ctypes array, the *row*: a
segment per component read (its outputs, as ``fmi2GetReal`` writes them) and
a segment per connection group whose values Python computes (function blocks
on the way).  A group without blocks whose sources lie side by side in the
row is set straight from there: no Python object is made for its values.  The
observer records the row as it is; the columns are picked out at the end.
"""

import ctypes

from hoverfmu.cosim.master.system import split_name


class _Link:
    """The connections between one source and one target component."""

    def __init__(self, source, target):
        self.source = source
        self.target = target
        self.source_indices = []  # into the source's outputs read
        self.target_names = []
        self.blocks = []  # one tuple of block callables per connection
        self.source_offset = None  # row index of the source's segment
        self.offset = None  # row index of the values set: in the source's segment, or the link's own

    @property
    def passes_through(self):
        """True when the target can be set from the source's segment: no blocks, sources in a row."""
        first = self.source_indices[0]
        return (not any(self.blocks)
                and self.source_indices == list(range(first, first + len(self.source_indices))))


def _deliverer(row, link, set_values):
    """A function that computes a link's values from the row (through its blocks), then sets them."""
    offset = link.offset
    sources = [(link.source_offset + index, blocks) for index, blocks in zip(link.source_indices, link.blocks)]

    def deliver():
        target = offset
        for source, blocks in sources:
            value = row[source]
            for block in blocks:
                value = block(value)
            row[target] = value
            target += 1
        set_values()
    return deliver


def _outputs_and_links(system, order, step, n_steps):
    """({component: outputs to read, in order}, [_Link]) of a system: the sources of its connections,
    then its observed outputs (an observed input fed by a connection records what the connection delivers)."""
    needed = {name: [] for name in order}

    def output_index(qualified):
        component, variable = split_name(qualified)
        if variable not in needed[component]:
            needed[component].append(variable)
        return component, needed[component].index(variable)

    links = {}
    for connection in system.connections:
        source, index = output_index(connection.source)
        target, variable = split_name(connection.target)
        link = links.setdefault((source, target), _Link(source, target))
        link.source_indices.append(index)
        link.target_names.append(variable)
        link.blocks.append(tuple(f.make(step, n_steps) for f in connection.functions))
    fed = {(link.target, name) for link in links.values() for name in link.target_names}
    for qualified in system.observed.values():
        if split_name(qualified) not in fed:
            output_index(qualified)
    return needed, list(links.values())


class FixedStepAlgorithm:
    """Exchange and step logic for a :class:`~hoverfmu.cosim.master.system.SystemDescription`.

    Parameters
    ----------
    system : SystemDescription
    slaves : dict
        Component name -> :class:`~hoverfmu.cosim.master.slave.FmuSlave`, instantiated.
    step : float
        Communication step h, s.
    n_steps : int
        Number of steps of the run (noise blocks draw their samples for it).

    After :meth:`exchange` the values of the communication point are in :attr:`row`;
    column ``columns[i]`` is ``row[column_indices[i]]``.
    """

    def __init__(self, system, slaves, step, n_steps):
        self.order = [c.name for c in system.components]
        rank = {name: i for i, name in enumerate(self.order)}
        needed, links = _outputs_and_links(system, self.order, step, n_steps)
        segment = self._lay_out_row(needed, links)
        self._observe(system, needed, links, segment)

        self._exchange = []  # in order: deliveries into a component, then its read; then the feedback
        for name in self.order:
            for link in links:
                if link.target == name and rank[link.source] < rank[name]:
                    self._exchange.append(self._delivery(link, slaves[name]))
            if needed[name]:
                self._exchange.append(slaves[name].prepared_real_call("fmi2GetReal", needed[name], self.row,
                                                                      segment[name]))
        for link in links:
            if rank[link.source] >= rank[link.target]:
                self._exchange.append(self._delivery(link, slaves[link.target]))
        self._time = ctypes.c_double(0.0)
        self._steppers = [slaves[name].prepared_step(self._time, step) for name in self.order]

    def _lay_out_row(self, needed, links):
        """Make :attr:`row` and place each link's values in it; return {component: offset of its outputs}."""
        width, segment = 0, {}
        for name in self.order:
            segment[name] = width
            width += len(needed[name])
        for link in links:
            link.source_offset = segment[link.source]
            if link.passes_through:
                link.offset = link.source_offset + link.source_indices[0]
            else:
                link.offset, width = width, width + len(link.target_names)
        self.row = (ctypes.c_double * max(width, 1))()  # one unused value if nothing is read: rows keep a width
        return segment

    def _observe(self, system, needed, links, segment):
        """:attr:`columns`, their places in the row and the bounds checked on them."""
        delivered = {(link.target, name): link.offset + i for link in links for i, name in enumerate(link.target_names)}
        self.columns = list(system.observed)
        self.column_indices = []
        for qualified in system.observed.values():
            component, variable = split_name(qualified)
            if (component, variable) in delivered:
                self.column_indices.append(delivered[(component, variable)])
            else:
                self.column_indices.append(segment[component] + needed[component].index(variable))
        observed_vars = list(system.observed.values())
        self._bounds = [(self.column_indices[observed_vars.index(q)], bound, self.columns[observed_vars.index(q)])
                        for q, bound in system.bounds.items()]

    def _delivery(self, link, target):
        set_values = target.prepared_real_call("fmi2SetReal", link.target_names, self.row, link.offset)
        return set_values if link.passes_through else _deliverer(self.row, link, set_values)

    def prepared_calls(self):
        """(exchange calls, steps) when every call of the loop is a prepared FMI call (no function
        block computes a value), for the compiled loop; else None."""
        if not all(hasattr(call, "plan") for call in self._exchange + self._steppers):
            return None
        return list(self._exchange), list(self._steppers)

    def bounds(self):
        """[(index into the row, bound, column)] of the bounded columns."""
        return list(self._bounds)

    def exchange(self):
        """Move data for the current communication point (into :attr:`row` and the inputs)."""
        for call in self._exchange:
            call()

    def out_of_bounds(self):
        """Name of the first bounded column whose magnitude exceeds its bound, else None."""
        row = self.row
        for index, bound, column in self._bounds:
            if not abs(row[index]) <= bound:  # also catches NaN
                return column
        return None

    def value(self, column):
        """The current value of an observed column."""
        return self.row[self.column_indices[self.columns.index(column)]]

    def step(self, t):
        """Step every component from t over the communication step."""
        self._time.value = t
        for do_step in self._steppers:
            do_step()
