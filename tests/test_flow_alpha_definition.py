"""One definition of alpha between the table and the published mass-flow law.

The table's alpha is the CFD's mass flow over A_flow sqrt(2 dp rho0): compressibility is
in it. The published law is alpha_inc * eps * sqrt(2 dp rho0), so the ROM must hand it
alpha_inc = alpha / eps. Before, it handed over the table's alpha and eps counted twice
(mass flow x0.87 at 0.3 bar, x0.71 from 1.4 bar up).
"""

from __future__ import annotations

import numpy as np
from CoolProp.CoolProp import PropsSI

from rom import load_scene
from rom.transient.assembly import assemble
from rom.transient.inputs import scene_gas_tables


def test_published_law_takes_the_incompressible_alpha() -> None:
    sc = load_scene(None, {"fidelity.mass_flow": "published"})
    asm = assemble(sc)
    table, fl = asm.table, asm.fluid
    p1, p0 = table.p1_pa, table.p1_pa + table.dp_pa
    gas = sc.gas
    kappa = np.array([PropsSI("CPMASS", "P", p, "T", gas.temperature_k, gas.fluid)
                      / PropsSI("CVMASS", "P", p, "T", gas.temperature_k, gas.fluid) for p in p0])
    # ISO 5167-2 nozzle expansibility at beta = 0 (written out, independent of fluids)
    tau = p1 / p0
    eps_iso = np.sqrt(kappa * tau ** (2 / kappa) / (kappa - 1)
                      * (1 - tau ** ((kappa - 1) / kappa)) / (1 - tau))
    choked = tau < (2 / (kappa + 1)) ** (kappa / (kappa - 1))
    ok = table.converged & ~choked[None, :]
    assert ok.any()
    ratio = fl.alpha[1:] * eps_iso[None, :] / table.alpha
    # The law's flux is interpolated in the gas tables, linearly in ln p0 and in pr: at
    # a point w, v of its cell the relative error is w(1-w)/2 h_x^2 (G ~ p0 along ln p0)
    # + v(1-v)/2 h_pr^2 |g''/g| (g = eps sqrt(1 - pr)), as tests/test_gas.py derives,
    # plus the gas tables' density, 1e-6 (test_gas). A double eps would give eps
    # itself here (0.71-0.87).
    g = scene_gas_tables(sc, table)
    hx, hpr = g.log_p_grid[1] - g.log_p_grid[0], g.pr_grid[1] - g.pr_grid[0]
    w = (np.log(p0) - g.log_p_grid[0]) / hx % 1.0
    v = tau / hpr % 1.0

    def gfun(x: np.ndarray) -> np.ndarray:
        return np.sqrt(kappa * x ** (2 / kappa) / (kappa - 1)
                       * (1 - x ** ((kappa - 1) / kappa)))  # eps sqrt(1 - pr)

    d = 1e-4
    g2 = np.abs((gfun(tau + d) - 2 * gfun(tau) + gfun(tau - d)) / d**2 / gfun(tau))
    bound = w * (1 - w) / 2 * hx**2 + v * (1 - v) / 2 * hpr**2 * g2 + 1e-6
    for i, j in zip(*np.nonzero(ok), strict=True):
        assert abs(ratio[i, j] - 1.0) <= bound[j], (i, j, ratio[i, j], bound[j])
