"""Fixed-step algorithm: what happens at one communication point.

At t_k, for each component in evaluation order: set the inputs that come from
components already evaluated, then read its outputs.  Then set the feedback
inputs (from components evaluated later), record, and step every component
from t_k to t_k + h.  Each source is read with one ``fmi2GetReal`` and each
(source, target) pair written with one ``fmi2SetReal`` per step.
"""

from hoverfmu.cosim.master.system import split_name


class _Link:
    """The connections between one source and one target component."""

    def __init__(self, source, target, source_indices, target_names, blocks):
        self.source = source
        self.target = target
        self.source_indices = source_indices
        self.target_names = target_names
        self.blocks = blocks  # one tuple of block callables per connection
        self.values = []
        self.setter = None

    def deliver(self, outputs):
        source = outputs[self.source]
        values = self.values
        for i, (index, blocks) in enumerate(zip(self.source_indices, self.blocks)):
            value = source[index]
            for block in blocks:
                value = block(value)
            values[i] = value
        self.setter(values)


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
    """

    def __init__(self, system, slaves, step, n_steps):
        self.order = [c.name for c in system.components]
        rank = {name: i for i, name in enumerate(self.order)}
        needed = {name: [] for name in self.order}

        def output_index(qualified):
            component, variable = split_name(qualified)
            if variable not in needed[component]:
                needed[component].append(variable)
            return component, needed[component].index(variable)

        links = {}
        for connection in system.connections:
            source, index = output_index(connection.source)
            target, variable = split_name(connection.target)
            link = links.setdefault((source, target), _Link(source, target, [], [], []))
            link.source_indices.append(index)
            link.target_names.append(variable)
            link.blocks.append(tuple(f.make(step, n_steps) for f in connection.functions))
        for link in links.values():
            link.values = [0.0] * len(link.target_names)
            link.setter = slaves[link.target].real_setter(link.target_names)

        delivered = {(link.target, name): (link, i)
                     for link in links.values() for i, name in enumerate(link.target_names)}
        self._observed = []
        for qualified in system.observed.values():
            component, variable = split_name(qualified)
            if (component, variable) in delivered:
                self._observed.append(("link",) + delivered[(component, variable)])
            else:
                self._observed.append(("output",) + output_index(qualified))
        self.columns = list(system.observed)
        observed_vars = list(system.observed.values())
        self._bounds = [(observed_vars.index(q), bound) for q, bound in system.bounds.items()]

        self._readers = {name: slaves[name].real_getter(needed[name]) for name in self.order if needed[name]}
        self._plan = []  # (links to deliver before reading, component to read)
        for name in self.order:
            forward = [l for l in links.values() if l.target == name and rank[l.source] < rank[name]]
            self._plan.append((forward, name))
        self._feedback = [l for l in links.values() if rank[l.source] >= rank[l.target]]
        self._steppers = [slaves[name].stepper() for name in self.order]
        self.outputs = {}

    def exchange(self):
        """Move data for the current communication point; return the observed row."""
        outputs = self.outputs
        readers = self._readers
        for forward, name in self._plan:
            for link in forward:
                link.deliver(outputs)
            if name in readers:
                outputs[name] = readers[name]()
        for link in self._feedback:
            link.deliver(outputs)
        return [outputs[ref[1]][ref[2]] if ref[0] == "output" else ref[1].values[ref[2]]
                for ref in self._observed]

    def out_of_bounds(self, row):
        """Name of the first bounded column whose magnitude exceeds its bound, else None."""
        for index, bound in self._bounds:
            if not abs(row[index]) <= bound:  # also catches NaN
                return self.columns[index]
        return None

    def step(self, t, h):
        for do_step in self._steppers:
            do_step(t, h)
