"""Mesh independence of a CFD case: alpha and c_pv at several resolutions.

    python tools/mesh_independence.py [--case axisymmetric|flapper3d] [--lift 2e-4]
                                      [--dp 3e4] [--resolutions 1,2,3] [--scheme upwind]
                                      [--max-iter 3000] [--land-cells 10] [--gap-cells 8]
                                      [--np 1]
                                      [--corner-cell-ratio 0.5 --lts-max-co 0.2
                                       --n-outer-correctors 2]
                                      [--time-average-s 6e-4 --discard-s 2e-4]
                                      [--via-dp 3e4,1e5] [--png study.png]
                                      [--work runs/mesh-independence]

Runs the same (lift, dp) case of the default scene's valve at each resolution (cell
counts scale with the factor in every direction; flapper3d: 8x per step), through the
batch runner's case path, and prints alpha and c_pv, their change from the next coarser
mesh, and whether each run met the convergence criteria.  Values are window means over
the last third of the iterations (at most 1000) of the inlet mass flow and the reed
force, with their standard deviation, so that a run whose plenum stays unsteady (not
converged by the table's criteria) still shows what it gives.  The issue's criterion:
the two finest converged meshes differ by less than 2 %.  Reruns reuse finished cases.

With ``--time-average-s T`` every resolution's steady result is continued in physical
time for T seconds (``rom.cfd.time_average``: Euler, adjustTimeStep at maxCo 1) and
alpha and c_pv are also given as means over ``[discard, T]``: on fine meshes the plenum
jet stays unsteady, the LTS run never settles and only a time average is physical.
The change between resolutions is then judged on the time averages.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from rom.cfd.batch.case_run import run_one
from rom.cfd.batch.coefficients import flow_coefficients
from rom.cfd.batch.factory import case_factory, load_case
from rom.cfd.batch.records import CaseResult, CaseStatus, read_result
from rom.cfd.monitors import read_force_history, read_series
from rom.cfd.settings import CASE_KINDS, DEFAULT_SCHEME, SCHEMES, WALL_FUNCTIONS
from rom.cfd.time_average import run_time_averaged
from rom.grid_convergence import grid_convergence
from rom.scene import load_scene


def finished(case_dir: Path, case: object) -> CaseResult | None:
    """The finished result in ``case_dir``, if it was run for ``case``.

    Raises
    ------
    SystemExit
        If ``case_dir`` holds a different case (another lift, dp or setting): reusing it
        would report its mass flow under this case's lift."""
    result = read_result(case_dir)
    if result is None:
        return None
    stored = load_case(case_dir)
    if stored != case:
        raise SystemExit(
            f"mesh_independence: {case_dir} holds a different case (lift {stored.lift_m!r} m, "
            f"dp {stored.dp_pa!r} Pa, {stored.provenance()}); wanted lift {case.lift_m!r} m, "
            f"dp {case.dp_pa!r} Pa, {case.provenance()}: use another --work")
    return result


def window_stats(case_dir: Path, scale: float, component: int, max_window: int = 1000
                 ) -> tuple[float, float, float, float]:
    """(mdot mean, mdot rel. std, force mean, force rel. std) over the final window: the
    last third of the iterations, at least 10 and at most ``max_window``."""
    pp = case_dir / "postProcessing"
    m = -read_series(pp / "mdotIn" / "0" / "surfaceFieldValue.dat")[:, 1] * scale
    f = read_force_history(pp / "reedForces" / "0" / "force.dat", component)[:, 1] * scale
    n = max(10, min(max_window, m.size // 3))
    return (float(m[-n:].mean()), float(m[-n:].std() / abs(m[-n:].mean())),
            float(f[-n:].mean()), float(f[-n:].std() / abs(f[-n:].mean())))


def plot_study(path: Path, rows: list[tuple], averaged: list[tuple], title: str) -> None:
    """alpha and c_pv against cells: LTS values (open = not converged), time averages,
    and a +-2 % band around the finest mesh's value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rom.atomic import atomic_path

    cells = np.array([r[1] for r in rows], dtype=float)
    conv = np.array([bool(r[2]) for r in rows])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for ax, k_lts, k_ta, name in ((axes[0], 3, 1, "alpha"), (axes[1], 5, 4, "c_pv")):
        lts = np.array([r[k_lts] for r in rows])
        ax.plot(cells, lts, "-", color="C0", lw=1)
        ax.plot(cells[conv], lts[conv], "o", color="C0", label="steady (LTS), converged")
        ax.plot(cells[~conv], lts[~conv], "o", mfc="none", color="C0",
                label="LTS window mean, not converged")
        ref = lts[-1]
        if averaged:
            ta = np.array([a[k_ta] for a in averaged])
            ax.plot(cells[: ta.size], ta, "s-", color="C1", label="time average (URANS)")
            ref = ta[-1]
        ax.axhspan(0.98 * ref, 1.02 * ref, color="0.85", label="finest +-2 %")
        ax.set_xscale("log")
        ax.set_xlabel("cells")
        ax.set_ylabel(name)
        for c, r in zip(cells, rows, strict=True):
            ax.annotate(f"res {r[0]}", (c, lts[list(cells).index(c)]), fontsize=7,
                        textcoords="offset points", xytext=(4, -10))
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="axisymmetric", choices=CASE_KINDS)
    ap.add_argument("--scene", default="discharge-60bar")
    ap.add_argument("--lift", type=float, default=2e-4)
    ap.add_argument("--dp", type=float, default=3e4)
    ap.add_argument("--resolutions", default="1,2,3")
    ap.add_argument("--scheme", default=DEFAULT_SCHEME, choices=list(SCHEMES),
                    help=f"convection scheme (default {DEFAULT_SCHEME}, the shipped tables')")
    ap.add_argument("--max-iter", type=int, default=3000, help="LTS iterations at resolution 1; "
                    "scaled with the resolution (pseudo-time information crosses more cells)")
    ap.add_argument("--land-cells", type=int, default=10)
    ap.add_argument("--gap-cells", type=int, default=None,
                    help="cells across the gap at resolution 1 (default: the case's 8)")
    ap.add_argument("--corner-cell-ratio", type=float, default=None,
                    help="lift-scaled corner refinement (corner_cell_ratio of either case kind)")
    ap.add_argument("--lts-max-co", type=float, default=None,
                    help="Courant number of the steady LTS run (default: the case's 0.5; "
                    "the corner-refined mesh needs 0.2 with --n-outer-correctors 2)")
    ap.add_argument("--n-outer-correctors", type=int, default=None,
                    help="PIMPLE outer correctors of the steady LTS run (default 1)")
    ap.add_argument("--np", type=int, default=1, help="MPI ranks per case")
    ap.add_argument("--timeout", type=float, default=3600.0)
    ap.add_argument("--time-average-s", type=float, default=0.0,
                    help="continue each case in physical time for this long and average "
                    "(0 = no)")
    ap.add_argument("--discard-s", type=float, default=None,
                    help="start-up time left out of the time average (default 1/3 of it)")
    ap.add_argument("--max-co", type=float, default=1.0, help="Courant number of the "
                    "time-accurate continuation")
    ap.add_argument("--via-dp", default="",
                    help="comma-separated lower dp levels [Pa] run first, each started from "
                    "the previous (continuation, as the batch does; a cold start at high "
                    "dp crashes)")
    ap.add_argument("--png", default="", help="also plot alpha and c_pv against the cell "
                    "count into this PNG")
    ap.add_argument("--wall-function", default=None, choices=sorted(WALL_FUNCTIONS),
                    help="wall treatment of nut (default: the case's nutk)")
    ap.add_argument("--work", default="runs/mesh-independence")
    args = ap.parse_args(argv)
    via = [float(v) for v in args.via_dp.split(",") if v.strip()]
    scene = load_scene(args.scene)
    rows = []
    averaged = []
    for res_factor in [int(r) for r in args.resolutions.split(",")]:
        make = case_factory(args.case, scene, resolution=res_factor, scheme=args.scheme,
                            land_cells=args.land_cells, gap_cells=args.gap_cells,
                            corner_cell_ratio=args.corner_cell_ratio,
                            max_co=args.lts_max_co,
                            n_outer_correctors=args.n_outer_correctors,
                            wall_function=args.wall_function)
        case = replace(make(args.lift, args.dp), max_iter=args.max_iter * res_factor)

        def coefficients(mdot: float, force: float, case=case) -> tuple[float, float]:  # noqa: ANN001
            a, c = flow_coefficients(mdot, force, case.lift_m, case.dp_pa,
                                     bore_diameter_m=case.bore_diameter_m, p1_pa=case.p1_pa,
                                     T0_K=case.T0_K, gas=scene.gas.fluid)
            return float(a), float(c)
        tag = f"land{args.land_cells}_" if args.case == "axisymmetric" else "3d_"
        if args.gap_cells is not None:
            tag += f"gap{args.gap_cells}_"
        if args.corner_cell_ratio is not None:
            tag += f"corner{args.corner_cell_ratio:g}_"
        if args.wall_function is not None:
            tag += f"{args.wall_function}_"
        if args.lts_max_co is not None or args.n_outer_correctors is not None:
            tag += f"co{args.lts_max_co or 0.5:g}_n{args.n_outer_correctors or 1}_"
        d = Path(args.work) / f"{args.scheme}_{tag}res{res_factor}"
        start = None
        for dp_lower in via:
            d_low = d.with_name(d.name + f"_dp{dp_lower:g}")
            low = replace(make(args.lift, dp_lower), max_iter=args.max_iter * res_factor)
            r_low = finished(d_low, low) or run_one(low, d_low, start, args.timeout,
                                                    n_procs=args.np)
            print(f"resolution {res_factor}, dp {dp_lower / 1e5:.2f} bar: converged "
                  f"{r_low.converged} ({r_low.reason[:60]})", flush=True)
            start = d_low
        r = finished(d, case) or run_one(case, d, start, args.timeout, n_procs=args.np)
        if r.status in (CaseStatus.CRASHED, CaseStatus.TIMED_OUT, CaseStatus.FAILED):
            print(f"resolution {res_factor}: {r.reason[:200]}; log tail:\n{r.log_tail}",
                  flush=True)
            return 2
        mdot, m_sd, force, f_sd = window_stats(d, case.force_scale, case.force_component)
        alpha, c_pv = coefficients(mdot, force)
        rows.append((res_factor, r.n_cells, r.converged, alpha, m_sd, c_pv, f_sd,
                     r.wall_time_s))
        print(f"resolution {res_factor}: {r.n_cells} cells, converged {r.converged} "
              f"({r.reason[:90]}), alpha {alpha:.4f}, c_pv {rows[-1][5]:.4f}, "
              f"{r.wall_time_s:.0f} s", flush=True)
        if args.time_average_s > 0:
            discard = (args.time_average_s / 3 if args.discard_s is None else args.discard_s)
            ta = run_time_averaged(
                d, d.with_name(d.name + f"_ta{args.time_average_s:g}"),
                duration_s=args.time_average_s, discard_s=discard,
                force_component=case.force_component, force_scale=case.force_scale,
                max_co=args.max_co, timeout_s=args.timeout, n_procs=args.np)
            t_alpha, t_cpv = coefficients(ta.mdot_in_kg_s, ta.force_n)
            averaged.append((res_factor, t_alpha, ta.mdot_in_rel_sd, ta.mdot_in_rel_drift,
                             t_cpv, ta.force_rel_sd, ta.force_rel_drift, ta.balance,
                             ta.completed, ta.wall_time_s))
            print(f"  time average over {discard * 1e3:.3f}-{args.time_average_s * 1e3:.3f} ms "
                  f"({ta.n_steps} steps, dt {ta.mean_dt_s:.2e} s, completed {ta.completed}): "
                  f"alpha {t_alpha:.4f}, c_pv {t_cpv:.4f}, in/out {ta.balance * 100:.2f} % "
                  f"({ta.storage_balance * 100:.2f} % net of the stored mass), "
                  f"{ta.wall_time_s:.0f} s", flush=True)
    print(f"{args.case}: lift {args.lift * 1e3:.3f} mm, dp {args.dp / 1e5:.2f} bar, "
          f"scheme {args.scheme}")
    print(f"{'res':>4s} {'cells':>7s} {'conv':>5s} {'alpha':>8s} {'(sd)':>7s} {'d_alpha':>8s} "
          f"{'c_pv':>8s} {'(sd)':>7s} {'d_c_pv':>8s} {'wall/s':>7s}")
    for k, (rf, nc, conv, al, asd, cp, csd, wt) in enumerate(rows):
        da = f"{(al / rows[k - 1][3] - 1) * 100:+.2f}%" if k else ""
        dc = f"{(cp / rows[k - 1][5] - 1) * 100:+.2f}%" if k else ""
        print(f"{rf:4d} {nc:7d} {conv!s:>5s} {al:8.4f} {asd * 100:6.2f}% {da:>8s} {cp:8.4f} "
              f"{csd * 100:6.2f}% {dc:>8s} {wt:7.0f}")
    if args.png:
        plot_study(Path(args.png), rows, averaged,
                   f"{args.case}, lift {args.lift * 1e3:.3f} mm, dp {args.dp / 1e5:.2f} bar, "
                   f"{args.scheme}")
        print(f"plot: {args.png}")
    if averaged:
        print(f"time averages (physical time, max Co {args.max_co:g}); sd and drift (second "
              "half over first half of the window) relative")
        print(f"{'res':>4s} {'alpha':>8s} {'(sd)':>7s} {'(drift)':>8s} {'d_alpha':>8s} "
              f"{'c_pv':>8s} {'(sd)':>7s} {'(drift)':>8s} {'d_c_pv':>8s} {'in/out':>7s} "
              f"{'done':>5s} {'wall/s':>7s}")
        for k, (rf, al, asd, adr, cp, csd, cdr, bal, done, wt) in enumerate(averaged):
            da = f"{(al / averaged[k - 1][1] - 1) * 100:+.2f}%" if k else ""
            dc = f"{(cp / averaged[k - 1][4] - 1) * 100:+.2f}%" if k else ""
            print(f"{rf:4d} {al:8.4f} {asd * 100:6.2f}% {adr * 100:+7.2f}% {da:>8s} {cp:8.4f} "
                  f"{csd * 100:6.2f}% {cdr * 100:+7.2f}% {dc:>8s} {bal * 100:6.2f}% "
                  f"{done!s:>5s} {wt:7.0f}")
        print_grid_convergence([a[0] for a in averaged], {
            "alpha": [a[1] for a in averaged], "c_pv": [a[4] for a in averaged]})
        return 0 if all(a[8] for a in averaged) else 1
    print_grid_convergence([r[0] for r in rows], {
        "alpha": [r[3] for r in rows], "c_pv": [r[5] for r in rows]})
    return 0 if np.all([r[2] for r in rows]) else 1


def print_grid_convergence(resolutions: list[int], series: dict[str, list[float]]) -> None:
    """Observed order, extrapolated value and GCI of the three finest resolutions.

    Cell sizes go as 1 / resolution (every count scales with it)."""
    if len(resolutions) < 3:
        return
    order = np.argsort(resolutions)[::-1][:3]  # finest first
    h = tuple(1.0 / resolutions[k] for k in order)
    res_text = ", ".join(str(resolutions[k]) for k in order)
    for name, values in series.items():
        try:
            g = grid_convergence(tuple(values[k] for k in order), h)
        except ValueError as exc:  # repeated resolutions, a NaN mean: say so, keep the exit code
            print(f"grid convergence of {name}: not estimable ({exc})")
            continue
        line = (f"grid convergence of {name} (resolutions {res_text}, Celik et al. 2008): "
                f"{g.kind}, change between the two finest {g.rel_change_fine * 100:.2f} %")
        if g.kind == "monotone":
            line += (f", observed order {g.order:.2f}, extrapolated {g.extrapolated:.4f}, "
                     f"GCI_fine {g.gci_fine * 100:.2f} %")
        print(line)


if __name__ == "__main__":
    raise SystemExit(main())
