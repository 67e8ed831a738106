"""The supernova remnant at the paper's scale: does it set up and step within this machine's
memory, and what does one step cost?

Builds ``inputs/snr.nml`` with 257,776 ejecta particles and ``mass_ratio`` 4.7 (which gives
the paper's 10 pc box an 85^3-cell bcc lattice: 1,223,082 ambient particles after the cut, the
nearest whole-cell lattice to the paper's 1,206,576), ``relax = 'none'`` by default (the
relaxation costs about one step per relaxation step: ``--relax-steps K`` times K of them),
then times the first force evaluation (which also converges h from the set-up's guesses)
and ``--steps`` kick-drift-kick steps with the run's own time step. Prints the wall time of
each phase, the seconds and microseconds per particle per step, the time step (and what set
it), the peak resident memory (ru_maxrss) and the driver's memory estimate.

Not part of the test suite. On the shared 2-core machine the timings are noisy.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_snr_paper_scale.py [--steps 3]
        [--threads 2] [--scheme iad0] [--relax-steps 0] [--ejecta 257776] [--nb 100]
        [--ambient-gap 0.5] [--direction gradient|radial]

``--ambient-gap`` is ``&snr ambient_gap`` (default: the namelist's 0.5, half an ambient
spacing between the two sets; 0: the lattice cut at R_ej, where an ambient point can sit next
to an edge ejecta particle: the first step collapses to ~256 s at this scale, see
benchmarks/snr_dt_diagnosis.py and the README), ``--direction`` is ``&viscosity direction``.
"""
from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def rss_gib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--scheme", default="iad0")
    ap.add_argument("--ejecta", type=int, default=257776)
    ap.add_argument("--mass-ratio", type=float, default=4.7)
    ap.add_argument("--nb", type=float, default=100.0)
    ap.add_argument("--relax-steps", type=int, default=0)
    ap.add_argument("--ambient-gap", type=float, default=None, help="default: the namelist's (0.5)")
    ap.add_argument("--direction", default="gradient", choices=["gradient", "radial"])
    a = ap.parse_args()

    from pysph_iad.run.edges import available_bytes, estimate_bytes
    from pysph_iad.scenes.loader import load_config
    from pysph_iad.scenes.snr.model import PC
    from pysph_iad.scenes.snr.remnant import centre, setup
    from pysph_iad.timestepping.integrator import kdk_step
    from pysph_iad.timestepping.step import Step, set_threads

    set_threads(a.threads)
    snr = {"ejecta_particles": a.ejecta, "mass_ratio": a.mass_ratio}
    if a.ambient_gap is not None:
        snr["ambient_gap"] = a.ambient_gap
    if a.relax_steps > 0:
        snr |= {"relax": "tangential", "relax_max_steps": a.relax_steps, "relax_tol": 1e-9}
    else:
        snr["relax"] = "none"
    cfg = load_config(ROOT / "inputs" / "snr.nml", {"snr": snr, "sph": {"nb": a.nb, "scheme": a.scheme, "preset": "paper"},
                                                   "viscosity": {"direction": a.direction}})
    t = time.perf_counter()
    state = setup(cfg)
    t_setup = time.perf_counter() - t
    n_ej = int((state.origin == 1).sum())
    print(f"set-up: {n_ej} ejecta + {state.n - n_ej} ambient = {state.n} particles in "
          f"{t_setup:.1f} s (relaxation steps: {a.relax_steps}); peak RSS {rss_gib():.2f} GiB")
    avail = available_bytes()
    print(f"the driver's memory estimate (pysph_iad.run.edges): {estimate_bytes(state.n, a.nb) / 2**30:.2f} "
          f"GiB; available: {'?' if avail is None else f'{avail / 2**30:.1f}'} GiB")
    step = Step.from_config(cfg)
    t = time.perf_counter()
    rep = step.compute(state)
    t_first = time.perf_counter() - t
    state.dt = rep.dt
    print(f"first evaluation (h converged from the guesses): {t_first:.1f} s, dt {rep.dt:.3e} s "
          f"({rep.dt_criterion}), nb mean {rep.nneigh_mean:.1f}; peak RSS {rss_gib():.2f} GiB")
    walls, cpus = [], []
    for k in range(a.steps):
        t, c = time.perf_counter(), time.process_time()
        state, rep = kdk_step(state, step, state.dt)
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
        state.dt = rep.dt
        i = int(np.argmin(step.dt_part))
        print(f"step {k + 1}: {walls[-1]:.2f} s wall, {cpus[-1]:.2f} s CPU ({1e6 * walls[-1] / state.n:.2f} "
              f"us/particle), t {state.time:.3e} s, next dt {rep.dt:.3e} s ({rep.dt_criterion}, "
              f"set by an {'ejecta' if state.origin[i] == 1 else 'ambient'} particle at r/R_ej "
              f"{np.linalg.norm(state.pos[i] - centre(cfg)) / (cfg.scene.r_ej * PC):.3f}); "
              f"peak RSS {rss_gib():.2f} GiB", flush=True)
    if walls:
        walls.sort()
        med = walls[len(walls) // 2]
        print(f"median step {med:.2f} s = {1e6 * med / state.n:.2f} us per particle per step "
              f"({a.threads} threads, {a.scheme}, nb {a.nb:g}); peak RSS {rss_gib():.2f} GiB "
              f"= {rss_gib() * 2**30 / state.n:.0f} B per particle; median CPU "
              f"{sorted(cpus)[len(cpus) // 2]:.2f} s per step")


if __name__ == "__main__":
    main()
