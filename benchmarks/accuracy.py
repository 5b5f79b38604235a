"""Full-length accuracy of the co-simulation against the reference solver.

For every acceptance case (six species ES J=z^2 10 s, hawkmoth with delay
0.047 s, hawkmoth ES with washout, low-pass and demodulation phase (the
stored trace hawkmoth_es_z2_w0_0.2_filters), hawkmoth hand-tuned PID 20 s)
and every wiring,
prints max|z_cosim - z_ref| / max|z_ref| at several communication steps, and
the ES/PID step metrics beside the paper's tab:ES_PID_disturbance.
The reference solves dominate the run time (about 1 min on 2 cores).

Usage: python benchmarks/accuracy.py [--steps 5e-4,1e-3,2e-3] [--workers 2]
"""

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from hoverfmu.cosim.hover.paper import ES_VS_HAND_PID
from hoverfmu.cosim.hover.scenario import DEFAULT_STEP, Scenario
from hoverfmu.cosim.verification.traces import CATALOG
from hoverfmu.fmus.common.species import SPECIES

FILTERED = CATALOG["hawkmoth_es_z2_w0_0.2_filters"][0]

CASES = [(f"{s} ES", Scenario(species=s)) for s in SPECIES] + [
    ("hawkmoth ES delay 0.047 s", Scenario(delay=0.047)),
    ("hawkmoth ES filters", FILTERED),
    ("hawkmoth hand PID 20 s", Scenario(controller="pid", t_end=20.0)),
]
GRID = 0.01  # compare on a common 10 ms grid so that every step size shares the reference


def _errors(job):
    from hoverfmu.cosim import reference, run

    label, scenario, steps, tau_steps = job
    base = scenario.with_options(step=GRID / 10, record_every=10)
    ref, ref_summary = reference(base)
    z_ref = ref.column("z")
    out = {"label": label, "summary": ref_summary, "harmonic": {}, "tau": {}}
    for wiring, step_list in (("harmonic", steps), ("tau", tau_steps)):
        for step in step_list:
            co, _ = run(scenario.with_options(step=step, wiring=wiring, record_every=int(round(GRID / step))))
            out[wiring][step] = float(np.max(np.abs(co.column("z") - z_ref)) / np.max(np.abs(z_ref)))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", default="5e-4,1e-3,2e-3,2.5e-3")
    parser.add_argument("--tau-steps", default="1e-4,5e-4")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    steps = [float(s) for s in args.steps.split(",")]
    tau_steps = [float(s) for s in args.tau_steps.split(",")]
    from hoverfmu.cosim.hover.fmu_store import fmu_paths

    fmu_paths()  # build once, before the workers start
    jobs = [(label, scenario, steps, tau_steps if "PID" not in label else [])
            for label, scenario in CASES]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_errors, jobs))

    header = "".join(f"{f'h={s:g}':>11}" for s in steps) + "".join(f"{f'tau {s:g}':>11}" for s in tau_steps)
    print(f"max|z_cosim - z_ref| / max|z_ref|   (default step {DEFAULT_STEP:g} s, bound 1e-3; tau wiring 5e-3)")
    print(f"{'case':<28}{header}")
    for r in results:
        cells = "".join(f"{r['harmonic'][s]:>11.1e}" for s in steps)
        cells += "".join(f"{r['tau'][s]:>11.1e}" if s in r["tau"] else f"{'':>11}" for s in tau_steps)
        print(f"{r['label']:<28}{cells}")
    es = next(r for r in results if r["label"] == "hawkmoth ES")["summary"]
    pid = next(r for r in results if r["label"].startswith("hawkmoth hand PID"))["summary"]
    paper = ES_VS_HAND_PID[0.2]
    print("\nhawkmoth w0 = 0.2 (reference solver)   ours      paper (tab:ES_PID_disturbance)")
    print(f"  ES  overshoot [%]                {es['overshoot_pct']:8.2f}   {paper[0]:8.2f}")
    print(f"  ES  settling [s]                 {es['settling_time_s']:8.3f}   {paper[2]:8.2f}")
    print(f"  PID overshoot [%]                {pid['overshoot_pct']:8.2f}   {paper[1]:8.2f}")
    print(f"  PID settling [s]                 {pid['settling_time_s']:8.3f}   {paper[3]:8.2f}")


if __name__ == "__main__":
    main()
