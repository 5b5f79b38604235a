"""Speed of the co-simulation against monolithic solves, measured in one run.

Prints, for the 10 s hawkmoth ES loop (J = z^2, w0 = 0.2):

* whole-process wall time (interpreter start, imports, FMU load, stepping,
  teardown) of the co-simulation at the default step, of the full CLI run
  (plus summary, which imports python-control, and the files), of the
  reference solver (DOP853, rtol 1e-10) and of scipy RK45 solves (rtol 1e-9,
  max_step 1e-3) with the shared pure-Python right-hand side and with a
  numpy-written one, each the median of --repeat runs, and their ratios;
* the master's overhead per communication step and per FMU (time in FMI calls
  minus the time the same Python model code takes when called directly);
* the error of the co-simulation against the reference.

Timings are compared as ratios from the same run: the machine is shared.
Usage: python benchmarks/bench_cosim.py [--repeat N]
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

COSIM = """
from hoverfmu.cosim.master.execution import simulate
from hoverfmu.cosim.hover.fmu_store import fmu_paths
from hoverfmu.cosim.hover.scenario import Scenario, build_system
scenario = Scenario(t_end=10.0)
result = simulate(build_system(scenario), fmu_paths({fmu_dir!r}), scenario.step, scenario.t_end)
assert result.status == "ok"
"""
CLI = [sys.executable, "-m", "hoverfmu.cosim.cli", "run", "--t-end", "10", "--fmu-dir"]
REFERENCE = """
from hoverfmu.cosim import Scenario, reference
result, summary = reference(Scenario(t_end=10.0))
assert summary["status"] == "ok"
"""
RK45 = """
from math import pi
from scipy.integrate import solve_ivp
from hoverfmu.fmus.common import physics
from hoverfmu.fmus.common.species import species_parameters
p = species_parameters("hawkmoth")
c, a, K, omega = (p["kd1"], p["kL"], p["kd2"], p["kd3"]), p["a_z2"], p["K_z2"], 2 * pi * p["f"]
def rhs(t, y):
    tau = physics.es_torque(t, y[4], a, omega)
    w_dot, phi_ddot = physics.plant_accelerations(y[2], y[3], tau, *c)
    return (y[2], y[3], w_dot, phi_ddot, physics.es_tau_hat_rate(t, y[0] * y[0], K, a, omega))
sol = solve_ivp(rhs, (0, 10), [0, 0, 0.2, 0, 0], method="RK45", rtol=1e-9, max_step=1e-3)
assert sol.success
"""
RK45_NUMPY = """
import numpy as np
from scipy.integrate import solve_ivp
kd1, kL, kd2, kd3, g = 0.0353739, 0.000621676, 0.33915, 16.5766, 9.81
a, K, omega = 180.0, 1e4, 2 * np.pi * 26.3
def rhs(t, x):
    z, phi, w, pd, th = x
    tau = th + a * omega * np.cos(omega * t)
    return np.array([w, pd, g - kd1 * np.abs(pd) * w - kL * pd**2,
                     -kd3 * w * pd - kd2 * np.abs(pd) * pd + tau, K * z**2 * a * omega * np.cos(omega * t)])
sol = solve_ivp(rhs, (0, 10), [0, 0, 0.2, 0, 0], method="RK45", rtol=1e-9, max_step=1e-3)
assert sol.success
"""


def whole_process(command, repeat):
    """Median wall time of a child process (a code string or an argument list)."""
    if isinstance(command, str):
        command = [sys.executable, "-c", command]
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def per_call(function, n=20000):
    started = time.perf_counter()
    for _ in range(n):
        function()
    return (time.perf_counter() - started) / n


def fmu_overheads(fmu_dir, step):
    """Per-FMU cost of one step's FMI calls, and of the same model code called directly."""
    from hoverfmu.cosim.hover.scenario import Scenario, build_system
    from hoverfmu.cosim.master.slave import FmuSlave
    from hoverfmu.fmus.build import model_class

    system = build_system(Scenario())
    rows = []
    for component, outputs, inputs in (("plant", ["z", "w", "phi", "phi_dot", "w_dot", "lift_to_weight"],
                                        ["tau_bias", "tau_sin", "tau_cos"]),
                                       ("controller", ["tau_bias", "tau_sin", "tau_cos", "tau", "tau_hat", "J"],
                                        ["z"])):
        spec = system.component(component)
        slave = FmuSlave(Path(fmu_dir) / f"{spec.model}.fmu", component)
        slave.instantiate(spec.parameters, 0.0, 1e6)
        get, put, do_step = slave.real_getter(outputs), slave.real_setter(inputs), slave.stepper()
        values = get()[: len(inputs)] if component == "plant" else [0.05]
        clock = {"t": 0.0}

        def fmi_step():
            put(values)
            do_step(clock["t"], step)
            clock["t"] += step
            get()
        fmi = per_call(fmi_step, 5000)
        slave.close()

        model = model_class(spec.model)(instance_name=component)
        for name, value in spec.parameters.items():
            setattr(model, name, value)
        model.exit_initialization_mode()
        clock["t"] = 0.0

        def direct_step():
            for name, value in zip(inputs, values):
                setattr(model, name, value)
            model.update_outputs()
            model.do_step(clock["t"], step)
            clock["t"] += step
            model.get_real([0])
        direct = per_call(direct_step, 5000)
        rows.append((spec.model, fmi, direct))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from hoverfmu.cosim import Scenario, reference, run
    from hoverfmu.cosim.hover.scenario import DEFAULT_STEP
    from hoverfmu.fmus.build import build_all_isolated

    with tempfile.TemporaryDirectory() as fmu_dir:
        build_all_isolated(fmu_dir)
        t_cosim = whole_process(COSIM.format(fmu_dir=fmu_dir), args.repeat)
        with tempfile.TemporaryDirectory() as out:
            t_cli = whole_process(CLI + [fmu_dir, "--out", out], args.repeat)
        t_ref = whole_process(REFERENCE, args.repeat)
        t_rk45 = whole_process(RK45, args.repeat)
        t_rk45_numpy = whole_process(RK45_NUMPY, args.repeat)
        result, summary = run(Scenario(t_end=10.0), fmu_dir)
        ref, _ = reference(Scenario(t_end=10.0))
        tau_result, _ = run(Scenario(t_end=10.0, wiring="tau", step=1e-4, record_every=int(DEFAULT_STEP / 1e-4)),
                            fmu_dir)
        overheads = fmu_overheads(fmu_dir, DEFAULT_STEP)

    z_ref = ref.column("z")
    error = np.max(np.abs(result.column("z") - z_ref)) / np.max(np.abs(z_ref))
    tau_error = np.max(np.abs(tau_result.column("z") - z_ref)) / np.max(np.abs(z_ref))
    steps = summary["steps"]
    print(f"hawkmoth ES J=z^2, w0 = 0.2, 10 s; co-simulation step {DEFAULT_STEP:g} s ({steps} steps), "
          f"median of {args.repeat} whole-process runs")
    print(f"{'run':<44}{'wall [s]':>10}{'ratio to RK45':>15}")
    for name, seconds in (("co-simulation (fmpy master, 2 FMUs)", t_cosim),
                          ("hoverfmu run (+ summary, CSV, JSON, PNG)", t_cli),
                          ("reference solver (DOP853, rtol 1e-10)", t_ref),
                          ("RK45 rtol 1e-9, max_step 1e-3 (physics.py)", t_rk45),
                          ("RK45 same, numpy-written right-hand side", t_rk45_numpy)):
        print(f"{name:<44}{seconds:>10.2f}{seconds / t_rk45:>15.2f}")
    print(f"co-simulation stepping loop alone: {summary['wall_time_s']:.2f} s "
          f"({summary['wall_time_s'] / steps * 1e6:.0f} us per communication step)")
    print(f"\n{'FMU':<16}{'FMI step [us]':>15}{'model code [us]':>17}{'overhead [us]':>15}")
    total = 0.0
    for model, fmi, direct in overheads:
        total += fmi - direct
        print(f"{model:<16}{fmi * 1e6:>15.1f}{direct * 1e6:>17.1f}{(fmi - direct) * 1e6:>15.1f}")
    print(f"master + FMI overhead per communication step: {total * 1e6:.1f} us (set + doStep + get, both FMUs)")
    print(f"\nerror vs reference, max|dz|/max|z|: harmonic wiring at {DEFAULT_STEP:g} s {error:.2e}; "
          f"tau wiring at 1e-4 s {tau_error:.2e}")
    print(f"target: co-simulation / RK45 <= 0.30 -> {t_cosim / t_rk45:.2f} "
          f"({t_cosim / t_rk45_numpy:.2f} against the numpy-written RK45)")


if __name__ == "__main__":
    main()
