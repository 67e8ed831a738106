"""Static radial force balance of a Lane-Emden star under a scheme's forces (issue 9: which way
a method's discrete equilibrium moves a star's surface, in seconds instead of a relaxed run).

    python -m pysph_iad star-balance inputs/polytrope_n2.5.nml [--placement stretched]
        [--set group.key=value ...] [--cache DIR]

The star's particles are placed by its mass profile (``--placement``: the namelist's, or
'stretched', a lattice stretched radially, whose shells carry little radial noise) and relaxed
tangentially (the paper's way: the radii, hence the Lane-Emden mass profile, are kept; cached
per namelist and placement in ``--cache``). Each particle's u is then put on its model adiabat
at the scheme's own density (three evaluations), and one evaluation gives the total
acceleration. Printed per radial decile (inner -> outer) and for the outermost 1% of the
particles (what the scene's R_s measures): sum m a_r / sum m |g_r|, the net radial force as a
fraction of gravity (g by direct summation with the run's softening). Zero is equilibrium at
the model's structure; > 0 pushes that shell out (the star's surface inflates in a
relaxation), < 0 pulls it in.
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np



def _config(nml: str, sets: list[str]):
    """The namelist with ``group.key=value`` sets, from &sph preset = 'paper' (the schemes as
    the paper has them; a set of sph.preset wins)."""
    from pysph_iad.scenes.loader import load_config, parse_sets
    over: dict[str, dict] = {"sph": {"preset": "paper"}}
    for group, kv in parse_sets(sets).items():   # the command line's own --set reading
        over.setdefault(group, {}).update(kv)
    return load_config(nml, over)


def balance(nml: str, sets: list[str], placement: str | None, cache: Path) -> tuple[list[float], float]:
    from pysph_iad.scenes.polytrope import star as S
    from pysph_iad.timestepping.step import Step

    place_over = [f"polytrope.placement={placement}"] if placement else []
    cfg = _config(nml, [*sets, *place_over, "polytrope.relax=none"])
    model = S.model(cfg)
    state = S.place(cfg, model)
    cache.mkdir(parents=True, exist_ok=True)
    key = cache / f"tangential_{Path(nml).stem}_{cfg.scene.placement}_{cfg.scene.particles}_{cfg.scene.seed}.npz"
    if key.exists():
        saved = np.load(key)
        pos = dict(zip(saved["ids"].tolist(), saved["pos"]))
        state.pos[:] = np.array([pos[i] for i in state.ids.tolist()])
    else:
        # the tangential relaxation with the namelist's own scheme (as the scene relaxes)
        base = _config(nml, [*place_over, "polytrope.relax=tangential"])
        relaxed, _ = S.relax_star(base, state.copy(), log=lambda *a: None)
        np.savez(key, ids=relaxed.ids, pos=relaxed.pos)
        pos = dict(zip(relaxed.ids.tolist(), relaxed.pos))
        state.pos[:] = np.array([pos[i] for i in state.ids.tolist()])
    step = Step.from_config(cfg)
    gam = cfg.eos.gamma
    for _ in range(3):
        step.compute(state)
        r = np.linalg.norm(state.pos - S.centre_of_mass(state), axis=1)
        state.u[:] = S._entropy(cfg, model, r) * state.rho ** (gam - 1.0) / (gam - 1.0)
    step.compute(state)
    xc = state.pos - S.centre_of_mass(state)
    r = np.linalg.norm(xc, axis=1)
    ar = np.einsum("ij,ij->i", xc, state.acc) / r
    grav = step.term("gravity").gravity
    gr = np.einsum("ij,ij->i", xc, grav.direct(state.pos, state.mass, state.h).acc) / r
    order = np.argsort(r)
    m = state.mass

    def frac(idx: np.ndarray) -> float:
        return float(np.sum(m[idx] * ar[idx]) / np.sum(m[idx] * np.abs(gr[idx])))

    outer = order[-max(1, int(round(cfg.scene.surface_fraction * state.n))):]
    return [frac(i) for i in np.array_split(order, 10)], frac(outer)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pysph_iad star-balance", description=__doc__.split("\n\n")[0])
    p.add_argument("namelist")
    p.add_argument("--placement", choices=("random", "stretched"), default=None)
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--cache", type=Path, default=Path(os.environ.get("TMPDIR", "/tmp")) / "pysph_iad_star_balance")
    a = p.parse_args(argv)
    deciles, outer = balance(a.namelist, a.set, a.placement, a.cache)
    print("net radial force / gravity by decile (inner -> outer):",
          " ".join(f"{b:+.3f}" for b in deciles), f"| outermost 1%: {outer:+.3f} |", " ".join(a.set))
    return 0
