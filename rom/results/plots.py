"""PNG plots of a run: lift and pressure, mass flow, oscillation frequency."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rom.atomic import atomic_path  # noqa: E402
from rom.results.result_file import Result, interval_frequencies, open_threshold_m  # noqa: E402


def _save(fig: plt.Figure, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path


def plot_result(res: Result, out_dir: str | Path,
                baseline: Result | None = None) -> list[Path]:
    """Write ``lift_pressure.png``, ``mass_flow.png`` and ``frequency.png``.

    ``baseline`` (e.g. the 1D model) is drawn dashed for comparison.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_ms = res.t_s * 1e3
    paths = []

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    a1.plot(t_ms, res.lift_m * 1e3, lw=0.8, label="reed lift at bore axis")
    a1.plot(t_ms, res.tip_lift_m * 1e3, lw=0.6, alpha=0.6, label="reed tip lift")
    a1.plot(t_ms, res.retainer_deflection_m * 1e3, lw=0.8, label="retainer deflection at bore")
    a1.axhline(res.scene.retainer.lift_at_bore_m * 1e3, color="k", ls=":", lw=0.8,
               label="max mechanical lift")
    if baseline is not None:
        a1.plot(baseline.t_s * 1e3, baseline.lift_m * 1e3, "k--", lw=0.8,
                label=f"{baseline.model} model lift")
    a1.set_ylabel("lift / mm")
    a1.legend(loc="upper right", fontsize=8)
    a1.set_title(f"{res.scene.name} ({res.model} model)")
    a2.plot(t_ms, res.dp_pa / 1e5, color="C3", label="dp = p0 - p1")
    if np.any(res.line_pressure_pa > 0):
        a2b = a2.twinx()
        a2b.plot(t_ms, (res.line_pressure_pa - res.scene.gas.ambient_pressure_pa) / 1e5,
                 color="C4", lw=0.8, alpha=0.7)
        a2b.set_ylabel("line pressure (gauge) / bar", color="C4")
    a2.set_ylabel("dp / bar", color="C3")
    a2.set_xlabel("t / ms")
    fig.tight_layout()
    paths.append(_save(fig, out / "lift_pressure.png"))

    fig, a1 = plt.subplots(figsize=(10, 4))
    a1.plot(t_ms, res.mdot_kg_s * 1e3, label="mass flow")
    if baseline is not None:
        a1.plot(baseline.t_s * 1e3, baseline.mdot_kg_s * 1e3, "k--", lw=0.8,
                label=f"{baseline.model} model")
    a1.set_ylabel("mass flow / (g/s)")
    a1.set_xlabel("t / ms")
    a1b = a1.twinx()
    a1b.plot(t_ms, res.mass_kg * 1e3, color="C2", label="cumulative mass")
    a1b.set_ylabel("cumulative mass / g", color="C2")
    a1.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    paths.append(_save(fig, out / "mass_flow.png"))

    fig, a1 = plt.subplots(figsize=(10, 4))
    ti, fi = interval_frequencies(res.t_s, res.lift_m, open_threshold_m(res.scene))
    a1.plot(ti * 1e3, fi, "o", ms=3, label=res.model)
    if baseline is not None:
        tb, fb = interval_frequencies(baseline.t_s, baseline.lift_m,
                                      open_threshold_m(baseline.scene))
        a1.plot(tb * 1e3, fb, "kx", ms=3, label=baseline.model)
    a1.set_xlabel("t / ms")
    a1.set_ylabel("frequency per interval / Hz")
    a1.set_title("oscillation frequency between successive lift maxima")
    a1.legend(fontsize=8)
    fig.tight_layout()
    paths.append(_save(fig, out / "frequency.png"))
    return paths
