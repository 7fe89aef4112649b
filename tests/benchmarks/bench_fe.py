"""Benchmark of the explicit FE solver (issue 4).

The paper's one-step case (w = 2.5 m, 200 s simulated, E = 180 GPa, no stiffness or mass
scaling) on one core: wall time, nanoseconds per element per step, peak memory, and the
same step in plain numpy (:mod:`spinweb.core.fe.reference`) timed in the same run.

Paired in the same run, the cost of the physical model: the step from the same states of the
default run (folded, arms out, slack web, deployed) with the undamped, frictionless, sticking
model (damping 0, mass_damping 0, contact_friction null), the example's (damping 0.05) and the
defaults (damping 0.05, mass_damping 0.02 1/s, contact_friction 0.3), interleaved and repeated,
the least time of each; the ratios, with the machine's load average before and after. Then
the shortest request of the case (the defaults) as a whole run.

The energy booking's cost (issue 12, ``--bookkeeping [COMMIT]`` for this part alone): the
step of today's kernel and of ``core/fe/kernels.py`` as it was before the booking (loaded from
git beside it, both compiled in this process) from the same states, interleaved, under the bare,
the example's and the default model; the least and the median of the repeats, the ratios to the
old kernel's example step, and whether the end positions are bit for bit the old kernel's.

Threads and stiffness (issue 17), paired in the same run: the step from the same states of the
default run with the serial kernel, the parallel kernel on 1 and 2 threads (``threads``) and
two serial runs at once (the machine's own ceiling for two threads at that moment),
interleaved, the least and the median of the repeats; then whole runs of the shortest request
(300 s; 10 s with ``--quick``) at ``stiffness_scale`` 1, 0.01 and 0.001, each on 1 and 2
threads, and of the w = 1.25 m mesh at 0.001, with the load average before and after
(``--threads-only``: this part alone; ``--threads-only --no-whole-runs``: the paired step alone).

    PYTHONPATH=backend .venv/bin/python tests/benchmarks/bench_fe.py          # full (200 s)
    PYTHONPATH=backend .venv/bin/python tests/benchmarks/bench_fe.py --quick  # 10 s simulated
    PYTHONPATH=backend .venv/bin/python tests/benchmarks/bench_fe.py --bookkeeping  # issue 12
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "backend"))

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from spinweb.core.fe import estimate, reference, run, solver  # noqa: E402  # noqa: E402
from spinweb.core.fe import kernels as K  # noqa: E402
from spinweb.core.fe.fold import initial_velocity  # noqa: E402


def case(t_end: float, mesh_width: float = 2.5) -> dict:
    p = json.loads((ROOT / "examples" / "fe_one_step_droop.json").read_text())
    p["simulation"]["t_end"] = t_end
    p["simulation"]["samples"] = max(2, round(t_end * 5) + 1)
    p["mesh_width"] = mesh_width
    p["snapshots"] = 20
    return p


BARE = {"damping": 0.0, "mass_damping": 0.0, "contact_friction": None}  # undamped, sticking
EXAMPLE = {"damping": 0.05, "mass_damping": 0.0, "contact_friction": None}  # the example's model
PHASES = {  # the default run's state at these times [s]: folded, arms out, slack, deployed
    "full": (0.0, 30.0, 60.0, 200.0),
    "quick": (0.0, 10.0),
}


def default_case(t_end: float) -> dict:
    """The shortest request of the same case: every optional field its default."""
    p = case(t_end)
    minimal = {k: p[k] for k in ("system", "control", "deployment", "mesh_width")}
    minimal["simulation"] = {"t_end": t_end, "samples": p["simulation"]["samples"]}
    minimal["snapshots"] = 0
    return minimal


def paired(times: tuple[float, ...], steps: int, repeats: int) -> dict:
    """The step's cost under the three models from the same states, in the same process:
    the default run's state at each of ``times``; from it ``steps`` kernel steps with the bare
    model (undamped, sticking), the example's (damping 0.05, sticking) and the defaults
    (damping 0.05, mass damping 0.02 1/s, friction 0.3), interleaved, ``repeats`` times; the
    least ns per element-step of each (the one least disturbed on a shared machine)."""
    base = default_case(max(times) or 1.0)
    states = default_states(times)
    variants = {"bare": BARE, "example": EXAMPLE, "defaults": {}}
    plans = {k: solver.plan({**base, **v}) for k, v in variants.items()}
    best: dict[str, dict[str, float]] = {k: {} for k in variants}
    load0 = os.getloadavg()
    for rep in range(repeats + 1):  # the first round compiles and warms up
        for T, (x, v, flag, omega) in states.items():
            for name, pl in plans.items():
                p, m = pl.params, pl.model
                st = solver._State(m, x, v, flag)
                if p.contact_friction is None:
                    st.flag[st.flag >= 3] = 1  # friction states as sticking contact (run())
                hub = np.zeros(K.H_SIZE)
                hub[K.H_OMEGA] = hub[K.H_OMEGA_PREV] = hub[K.H_OMEGA0] = omega
                hub[K.H_J] = m.hub_inertia
                beta = 2.0 * p.damping / m.omega_max()
                args = (*st.kernel_arrays(), beta, st.force, hub, p.control.pack(), pl.dt,
                        steps, m.hub_radius, p.hold_factor, p.mass_damping,
                        p.friction_coefficient, T, st.fdprev, st.fric)  # fmt: skip
                t0 = time.perf_counter()
                K.advance_jit(*args)
                ns = (time.perf_counter() - t0) / (steps * st.elem.shape[0]) * 1e9
                if rep > 0:
                    key = f"{T:g} s"
                    best[name][key] = min(best[name].get(key, math.inf), ns)
    load1 = os.getloadavg()
    mean = {k: float(np.mean(list(v.values()))) for k, v in best.items()}
    return {
        "steps": steps,
        "repeats": repeats,
        "ns_per_element_step": best,
        "mean_over_states": mean,
        "defaults_over_bare": mean["defaults"] / mean["bare"],
        "defaults_over_example": mean["defaults"] / mean["example"],
        "example_over_bare": mean["example"] / mean["bare"],
        "load_average_before": load0,
        "load_average_after": load1,
    }


def _start_state(pl, x, v, flag, omega):  # type: ignore[no-untyped-def]
    p, m = pl.params, pl.model
    st = solver._State(m, x, v, flag)
    if p.contact_friction is None:
        st.flag[st.flag >= 3] = 1
    hub = np.zeros(K.H_SIZE)
    hub[K.H_OMEGA] = hub[K.H_OMEGA_PREV] = hub[K.H_OMEGA0] = omega
    hub[K.H_J] = m.hub_inertia
    return st, hub, 2.0 * p.damping / m.omega_max()


def threads_paired(times: tuple[float, ...], steps: int, repeats: int, threads: int = 2) -> dict:
    """The default model's step from the default run's state at each of ``times``, interleaved,
    ``repeats`` times: the serial kernel, the parallel kernel on one thread and on ``threads``,
    and two serial runs at once on two threads (how much of a second core the machine gave at
    that moment: their throughput over one run's). The least and the median ns per
    element-step of each, the parallel kernel's cost on one thread over the serial kernel's,
    and the speed-up of ``threads`` (serial time over parallel time), with the load average
    before and after."""
    import threading

    from spinweb.core.fe.parallel import ParallelStepper

    pl = solver.plan(default_case(max(times) or 1.0))
    m = pl.model
    states = default_states(times)

    def kernel_args(T: float, state: tuple) -> tuple:
        st, hub, beta = _start_state(pl, *state)
        p = pl.params
        return st, (*st.kernel_arrays(), beta, st.force, hub, p.control.pack(), pl.dt, steps,
                    m.hub_radius, p.hold_factor, p.mass_damping, p.friction_coefficient, T,
                    st.fdprev, st.fric)  # fmt: skip

    names = ("serial", "parallel_1", f"parallel_{threads}", "two_serial_at_once")
    samples: dict[str, dict[str, list[float]]] = {k: {} for k in names}
    load0 = os.getloadavg()
    for rep in range(repeats + 1):
        for T, state in states.items():
            for name in names:
                st, args = kernel_args(T, state)
                if name == "serial":
                    t0 = time.perf_counter()
                    K.advance_jit(*args)
                elif name == "two_serial_at_once":
                    other = threading.Thread(target=K.advance_jit, args=kernel_args(T, state)[1])
                    t0 = time.perf_counter()
                    other.start()
                    K.advance_jit(*args)
                    other.join()
                else:
                    stepper = ParallelStepper(st.elem, st.x.shape[0], int(name.split("_")[1]))
                    t0 = time.perf_counter()
                    stepper.advance(*args)
                ns = (time.perf_counter() - t0) / (steps * st.elem.shape[0]) * 1e9
                if rep > 0:
                    samples[name].setdefault(f"{T:g} s", []).append(ns)
    load1 = os.getloadavg()
    least = {k: {s: min(v) for s, v in d.items()} for k, d in samples.items()}
    median = {k: {s: float(np.median(v)) for s, v in d.items()} for k, d in samples.items()}
    ser, one, many, two = names

    def ratios(x: dict) -> dict:
        return {
            "parallel_1_over_serial": {s: x[one][s] / x[ser][s] for s in x[ser]},
            f"speedup_{threads}": {s: x[ser][s] / x[many][s] for s in x[ser]},
            "two_serial_throughput": {s: 2.0 * x[ser][s] / x[two][s] for s in x[ser]},
        }

    return {
        "steps": steps,
        "repeats": repeats,
        "least_ns_per_element_step": least,
        "median_ns_per_element_step": median,
        "least": ratios(least),
        "median": ratios(median),
        "load_average_before": load0,
        "load_average_after": load1,
    }


def whole_runs(t_end: float) -> list[dict]:
    """The shortest request at several stiffness scales on 1 and 2 threads (in turn, so each
    pair shares the machine's load), and the w = 1.25 m mesh at the smallest scale."""
    rows = []
    cases = [(2.5, 1.0), (2.5, 0.01), (2.5, 0.001), (1.25, 0.001)]
    for w, scale in cases:
        for threads in (1, 2):
            p = {**default_case(t_end), "mesh_width": w, "stiffness_scale": scale}
            p["threads"] = threads
            load = os.getloadavg()[0]
            t0 = time.perf_counter()
            r = run(p)
            rows.append(
                {
                    "mesh_width": w,
                    "stiffness_scale": scale,
                    "threads": threads,
                    "wall_s": time.perf_counter() - t0,
                    "kernel_s": r.summary["kernel_time"],
                    "steps": r.summary["steps"],
                    "ns_per_element_step": r.summary["ns_per_element_step"],
                    "strain_max": r.summary["strain_max"],
                    "taut_fraction_final": r.summary["taut_fraction_final"],
                    "load_average_1min": load,
                }
            )
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    return rows


BEFORE_BOOKKEEPING = "fc3229e"  # the last commit of core/fe/kernels.py without the energy booking


def load_kernels(commit: str):  # type: ignore[no-untyped-def]
    """``core/fe/kernels.py`` as it was at ``commit`` (git), compiled beside today's: the file
    is written to a temporary folder and imported as a module of ``spinweb.core.fe`` (so its
    relative imports find today's ``_numba`` and ``control_kernels``)."""
    import importlib.util
    import tempfile

    src = subprocess.run(
        ["git", "-C", str(ROOT), "show", f"{commit}:backend/spinweb/core/fe/kernels.py"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    folder = Path(tempfile.gettempdir()) / f"spinweb-kernels-{commit}"
    folder.mkdir(exist_ok=True)
    path = folder / f"kernels_{commit}.py"
    if not path.exists() or path.read_text() != src:
        path.write_text(src)
    name = f"spinweb.core.fe._kernels_{commit}"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def default_states(times: tuple[float, ...]) -> dict:
    """The default run's state ``(x, v, flag, omega)`` at each of ``times`` [s]."""
    base = default_case(max(times) or 1.0)
    states = {}
    for T in times:
        if T == 0.0:
            pl = solver.plan(base)
            m = pl.model
            states[T] = (m.x, initial_velocity(m, pl.params.omega_0), m.flag, pl.params.omega_0)
        else:
            fs = run({**base, "simulation": {"t_end": T, "samples": int(T) + 1}}).final_state
            states[T] = (fs["x"], fs["v"], fs["flag"], fs["omega"])
    return states


def bookkeeping_paired(
    times: tuple[float, ...],
    steps: int,
    repeats: int,
    kernels: dict | None = None,
    states: dict | None = None,
) -> dict:
    """Issue 12's check: the step's cost with the energy booking against the kernel before it,
    both compiled in this process, from the same states of the default run, interleaved.

    ``kernels`` maps a name to a kernels module (default: ``"old"``, core/fe/kernels.py at
    ``BEFORE_BOOKKEEPING``, and ``"new"``, today's). Each runs ``steps`` steps from the state
    at each of ``times`` under the bare model (undamped, sticking), the example's (damping
    0.05, sticking) and the defaults, ``repeats`` times in turn; the least and the median ns
    per element-step of each, their means over the states, the ratios to the old kernel's
    example (the 6.1-ns case of the FE benchmark), and the largest difference of the end
    positions from the first kernel's under the same model (0.0: bit for bit the same).
    """
    if kernels is None:
        kernels = {"old": load_kernels(BEFORE_BOOKKEEPING), "new": K}
    if states is None:
        states = default_states(times)
    base = default_case(max(times) or 1.0)
    models = {"bare": BARE, "example": EXAMPLE, "defaults": {}}
    plans = {k: solver.plan({**base, **v}) for k, v in models.items()}
    # one set of state arrays per state and model, refilled in place before each kernel's run:
    # every kernel works on the same memory (the arrays' addresses, their cache-line and 4-KiB
    # offsets from each other, change a step's time by up to ~7 % from one allocation to the
    # next), and the kernels' order turns by one each repeat
    runs = {}
    for T, state in states.items():
        for model, pl in plans.items():
            st, hub, beta = _start_state(pl, *state)
            p = pl.params
            args = (*st.kernel_arrays(), beta, st.force, hub, p.control.pack(), pl.dt, steps,
                    pl.model.hub_radius, p.hold_factor, p.mass_damping, p.friction_coefficient,
                    T)  # fmt: skip
            work = (st.x, st.v, st.vprev, st.flag, st.force, hub, st.fdprev, st.fric)
            runs[T, model] = (st, args, work, tuple(a.copy() for a in work))
    names = list(kernels)
    samples: dict[str, dict[str, list[float]]] = {}
    ends: dict[str, np.ndarray] = {}
    load0 = os.getloadavg()
    for rep in range(repeats + 1):  # the first round compiles and warms up
        order = names[rep % len(names) :] + names[: rep % len(names)]
        for (T, model), (st, args, work, start) in runs.items():
            for kname in order:
                mod = kernels[kname]
                for a, a0 in zip(work, start, strict=True):
                    a[...] = a0
                call = args
                if "fdprev" in mod.advance_jit.py_func.__code__.co_varnames:
                    call = (*args, st.fdprev, st.fric)
                t0 = time.perf_counter()
                mod.advance_jit(*call)
                ns = (time.perf_counter() - t0) / (steps * st.elem.shape[0]) * 1e9
                key = f"{kname} {model}"
                if rep > 0:
                    samples.setdefault(key, {}).setdefault(f"{T:g} s", []).append(ns)
                else:
                    ends[f"{key} {T:g} s"] = st.x.copy()
    load1 = os.getloadavg()
    least = {k: {s: min(v) for s, v in d.items()} for k, d in samples.items()}
    median = {k: {s: float(np.median(v)) for s, v in d.items()} for k, d in samples.items()}
    mean_least = {k: float(np.mean(list(d.values()))) for k, d in least.items()}
    mean_median = {k: float(np.mean(list(d.values()))) for k, d in median.items()}
    first = next(iter(kernels))
    ref = f"{first} example"
    diff = {
        f"{kname} {model}": max(
            float(
                np.max(np.abs(ends[f"{kname} {model} {T:g} s"] - ends[f"{first} {model} {T:g} s"]))
            )
            for T in states
        )
        for kname in kernels
        for model in models
    }
    return {
        "steps": steps,
        "repeats": repeats,
        "least_ns_per_element_step": least,
        "median_ns_per_element_step": median,
        "mean_least": mean_least,
        "mean_median": mean_median,
        f"over_{first}_example_least": {k: v / mean_least[ref] for k, v in mean_least.items()},
        f"over_{first}_example_median": {k: v / mean_median[ref] for k, v in mean_median.items()},
        f"end_position_difference_from_{first}_m": diff,
        "load_average_before": load0,
        "load_average_after": load1,
    }


def cpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def time_numpy_step(p: dict, steps: int, numpy_steps: int) -> tuple[float, float]:
    """Seconds per step of the numba kernel and of the numpy twin, same model and state."""
    pl = solver.plan(p)
    m = pl.model
    out = []
    for fn, n in ((K.advance_jit, steps), (reference.advance_numpy, numpy_steps)):
        st = solver._State(m, m.x, initial_velocity(m, pl.params.omega_0), m.flag)
        hub = np.zeros(K.H_SIZE)
        hub[K.H_OMEGA] = hub[K.H_OMEGA_PREV] = pl.params.omega_0
        hub[K.H_J] = m.hub_inertia
        beta = 2.0 * pl.params.damping / m.omega_max()
        args = [
            *st.kernel_arrays(),
            beta,
            st.force,
            hub,
            pl.params.control.pack(),
            pl.dt,
            1,
            m.hub_radius,
            1.0,
            pl.params.mass_damping,
            pl.params.friction_coefficient,
            0.0,
            st.fdprev,
        ]
        if fn is K.advance_jit:
            args.append(st.fric)
        fn(*args)  # warm-up / compile
        args[16] = n
        t0 = time.perf_counter()
        fn(*args)
        out.append((time.perf_counter() - t0) / n)
    return out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument(
        "--no-whole-runs", action="store_true", help="with --threads-only: the paired step alone"
    )
    ap.add_argument("--quick", action="store_true", help="10 s simulated instead of 200 s")
    ap.add_argument("--json", type=Path, help="write the figures to this file")
    ap.add_argument("--threads-only", action="store_true", help="only the threads/stiffness part")
    ap.add_argument(
        "--bookkeeping",
        metavar="COMMIT",
        nargs="?",
        const=BEFORE_BOOKKEEPING,
        help="only the step against core/fe/kernels.py at COMMIT (default: the last one "
        f"before the energy booking, {BEFORE_BOOKKEEPING}), both in this process",
    )
    args = ap.parse_args()
    t_end = 10.0 if args.quick else 200.0
    if args.bookkeeping:
        res = {
            "machine": {"cpu": cpu_model(), "cores": os.cpu_count()},
            "against": args.bookkeeping,
            "bookkeeping_paired": bookkeeping_paired(
                PHASES["quick" if args.quick else "full"],
                300 if args.quick else 1000,
                3 if args.quick else 9,
                kernels={"old": load_kernels(args.bookkeeping), "new": K},
            ),
        }
        print(json.dumps(res, indent=2))
        if args.json:
            args.json.write_text(json.dumps(res, indent=2))
        return
    if args.threads_only:
        res = {
            "machine": {"cpu": cpu_model(), "cores": os.cpu_count()},
            "threads_paired": threads_paired(
                PHASES["quick" if args.quick else "full"],
                300 if args.quick else 2000,
                2 if args.quick else 7,
            ),
            "whole_runs": [] if args.no_whole_runs else whole_runs(10.0 if args.quick else 300.0),
        }
        print(json.dumps(res, indent=2))
        if args.json:
            args.json.write_text(json.dumps(res, indent=2))
        return

    t0 = time.perf_counter()
    run(case(0.01))  # JIT compile (or load from numba's cache)
    first_call = time.perf_counter() - t0

    p = case(t_end)
    est = estimate(p)
    tracemalloc.start()
    t0 = time.perf_counter()
    r = run(p)
    wall = time.perf_counter() - t0
    _, peak_py = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    ne = est["elements"]
    steps = r.summary["steps"]
    ns = r.summary["kernel_time"] / (steps * ne) * 1e9

    jit_step, np_step = time_numpy_step(p, 2000 if args.quick else 5000, 50 if args.quick else 200)
    pair = paired(PHASES["quick" if args.quick else "full"], 1000, 3 if args.quick else 9)
    t0 = time.perf_counter()
    rd = run(default_case(t_end))
    default_run = {
        "wall_s": time.perf_counter() - t0,
        "ns_per_element_step": rd.summary["ns_per_element_step"],
        "energy_balance_max": rd.summary["energy_balance_max"],
        "taut_fraction_final": rd.summary["taut_fraction_final"],
    }

    scaling = []
    for w in (5.0, 2.5, 1.25):
        e = estimate(case(200.0, w))
        scaling.append(
            {
                "mesh_width": w,
                "cells": round(100.0 / w),
                "nodes": e["nodes"],
                "elements": e["elements"],
                "time_step": e["time_step"],
                "steps": e["steps"],
                "element_steps": e["element_steps"],
                "predicted_wall_s": e["element_steps"] * ns * 1e-9,
            }
        )
    res = {
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
        },
        "case": f"paper one-step, droop 126 N m / pi/10, w = 2.5 m, {t_end:g} s simulated",
        "status": r.status,
        "first_call_s": first_call,
        "wall_s": wall,
        "kernel_s": r.summary["kernel_time"],
        "steps": steps,
        "time_step_s": r.summary["time_step"],
        "nodes": est["nodes"],
        "elements": ne,
        "ns_per_element_step": ns,
        "numba_us_per_step": jit_step * 1e6,
        "numpy_us_per_step": np_step * 1e6,
        "numpy_over_numba": np_step / jit_step,
        "peak_python_alloc_MB": peak_py / 1e6,
        "peak_rss_MB": rss / 1e6,
        "scaling": scaling,
        "paired_step_cost": pair,
        "bookkeeping_paired": bookkeeping_paired(
            PHASES["quick" if args.quick else "full"], 1000, 3 if args.quick else 9
        ),
        "default_request_run": default_run,
        "threads_paired": threads_paired(
            PHASES["quick" if args.quick else "full"],
            300 if args.quick else 2000,
            2 if args.quick else 7,
        ),
        "whole_runs": whole_runs(10.0 if args.quick else 300.0),
        "summary": {
            k: r.summary[k]
            for k in ("omega_hub_min", "t_deployed", "corner_radius_final", "taut_fraction_final")
        },
    }
    print(json.dumps(res, indent=2))
    if args.json:
        args.json.write_text(json.dumps(res, indent=2))
    if not args.quick and wall > 60.0:
        print(f"WARNING: {wall:.1f} s > the 60 s target", file=sys.stderr)
    if not math.isfinite(ns):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
