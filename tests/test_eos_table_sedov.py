"""A Sedov blast with the tabulated EOS matches the ideal-gas run within the table's
interpolation error. The table is the ideal gas gamma = 5/3 itself (ions + electrons, no
radiation) in the code units of the Sedov scene (rho ~ 1, u ~ 1e-5 .. 1e3): the axes of a
stellarcollapse.org file may span any range; here u = T[MeV] exactly (r_gas chosen so), and
the energy shift (1e-6) is what makes log(u + shift) curve in log T between the nodes."""
from __future__ import annotations

import numpy as np
import pytest
from sedov_runs import sedov_text

from pysph_iad.core.errors import RuntimeFailure
from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.physics.eos_table import MEV_K, ideal_radiation_table, read_table
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import config_from_text

SHIFT = 1e-6
R_GAS = 1.0 / (1.5 * 0.75 * MEV_K)      # e = 3/2 r_gas (1/4 + Ye) T_K = T[MeV] at Ye = 0.5
AXES = (np.linspace(-4.0, 1.5, 23), np.linspace(-7.0, 5.0, 121), np.array([0.4, 0.5, 0.6]))
IDEAL = "&eos\n  kind = 'ideal'\n  gamma = 1.6666666666666667\n/"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sedov_table")
    path = ideal_radiation_table(tmp / "ideal_code_units.h5", *AXES, SHIFT, r_gas=R_GAS, a_rad=0.0)
    base = sedov_text(16, "iad0").replace("t_end = 0.1", "t_end = 0.01")
    assert IDEAL in base
    out = {"texts": {}}
    for name, text in (("ideal", base), ("table", base.replace(
            IDEAL, f"&eos\n  kind = 'table'\n  table = '{path}'\n  ye_init = 0.5\n/"))):
        cfg = config_from_text(text, f"<sedov 16 {name}>")
        out["texts"][name] = (cfg, tmp)
        res = run(cfg, output_dir=tmp / name, quiet=True)
        out[name] = (res, read_diagnostics(tmp / name / "diagnostics.csv"))
    return path, out


def test_table_is_the_ideal_gas_within_its_interpolation_error(runs):
    path, out = runs
    tab = read_table(path)
    # the table's own error on the states the run visits
    a = out["table"][0].state
    p_exact = (2.0 / 3.0) * a.rho * a.u_pred
    err_p = np.abs(a.pressure / p_exact - 1)
    err_t = np.abs(a.temp / (MEV_K * a.u_pred) - 1)
    (ideal_res, _), (table_res, diag) = out["ideal"], out["table"]
    s0, s1 = ideal_res.state, table_res.state
    o0, o1 = np.argsort(s0.ids), np.argsort(s1.ids)
    du = np.abs(s1.u[o1] / s0.u[o0] - 1)
    dp = np.abs(s1.pressure[o1] / s0.pressure[o0] - 1)
    dx = np.max(np.abs(s1.pos[o1] - s0.pos[o0]))
    print(f"\nsteps {ideal_res.steps}/{table_res.steps}; table error on the run's states: P "
          f"{err_p.max():.2e}, T {err_t.max():.2e}; table run vs ideal: u {du.max():.2e}, "
          f"P {dp.max():.2e}, pos {dx:.2e}")
    assert ideal_res.steps == table_res.steps
    assert err_p.max() < 1e-3 and err_t.max() < 1e-3        # measured 3.4e-4
    assert dp.max() < 1e-3 and du.max() < 1e-5 and dx < 1e-9   # measured 3.4e-4, 2.1e-7, 4e-12
    assert int(diag["eos_clamp_temp"].max()) == 0 and int(diag["eos_clamp_ye"].max()) == 0
    assert np.all(s1.ye == 0.5) and np.all(s1.temp > 0)
    assert not s0.has("ye") and not s0.has("temp")      # an ideal-gas run carries neither


def test_a_table_run_restarts_bit_for_bit(runs):
    """T (the inversion's guess) and Ye are restart fields: a run restarted from a snapshot
    before its end (the middle one of those before the last: a restart at t_end is refused,
    nothing to do) ends on exactly the uninterrupted run's state, T and Ye included."""
    _, out = runs
    cfg, tmp = out["texts"]["table"]
    full = out["table"][0]
    snaps = sorted((tmp / "table").glob("snapshot_[0-9]*.hdf5"))
    middle = snaps[(len(snaps) - 1) // 2]
    again = run(cfg, output_dir=tmp / "table_restart", restart=middle, quiet=True)
    a, b = full.state, again.state
    assert a.time == b.time and a.step == b.step
    for name in ("pos", "vel", "u", "h", "rho", "pressure", "temp", "ye"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)


def _narrow_table_run(tmp_path, axes, extra: str = ""):
    path = ideal_radiation_table(tmp_path / "narrow.h5", *axes, SHIFT, r_gas=R_GAS, a_rad=0.0)
    text = sedov_text(12, "iad0").replace("t_end = 0.1", "t_end = 0.01").replace(
        IDEAL, f"&eos\n  kind = 'table'\n  table = '{path}'\n  ye_init = 0.5\n{extra}/")
    return config_from_text(text, "<sedov 12 narrow table>")


def test_clamping_warns_with_its_excursion(tmp_path, capsys):
    """A table whose rho axis stops at log10 rho = -0.1 (the blast's ambient rho0 = 1 and its
    shell lie beyond): a warning line on stderr names the count and the worst excursion in dex;
    with &eos clamp_max_fraction = 1 the run goes on to its end."""
    axes = (np.linspace(-4.0, -0.1, 23), AXES[1], AXES[2])
    cfg = _narrow_table_run(tmp_path, axes, "  clamp_max_fraction = 1.0\n")
    res = run(cfg, output_dir=tmp_path / "run", quiet=True)
    assert res.state.time == pytest.approx(0.01)
    err = capsys.readouterr().err
    warnings = [ln for ln in err.splitlines() if ln.startswith("pysph_iad: warning: the EOS table clamps")]
    assert warnings and "rho" in warnings[0] and "dex beyond the table's log10 rho" in warnings[0]
    assert len(warnings) <= 12          # when it starts and each time the count doubles


def test_clamping_past_the_fraction_stops_the_run(tmp_path):
    """The same table at the default &eos clamp_max_fraction = 0.05: every particle is clamped
    at the first evaluation of a step, so the run stops with the last good state written and
    the message naming the key (the issue's run had 4,040 of 4,096 clamped and no word)."""
    axes = (np.linspace(-4.0, -0.1, 23), AXES[1], AXES[2])
    cfg = _narrow_table_run(tmp_path, axes)
    assert cfg.eos.clamp_max_fraction == 0.05
    with pytest.raises(RuntimeFailure, match="clamp_max_fraction = 0.05"):
        run(cfg, output_dir=tmp_path / "run", quiet=True)
    assert list((tmp_path / "run").glob("*last_good.hdf5"))
