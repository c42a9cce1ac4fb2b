"""PNG plots of a run (lift and pressure, mass flow, oscillation frequency) and of mode shapes.

matplotlib is imported inside the plotting functions (Agg backend), so importing
:mod:`rom.results` stays cheap and needs no display.

A run's three figures are what a warm ``flapper run`` spent most of its plotting time
on (0.56 s of CPU for three PNGs, the lines themselves 0.02 s of it): they are
:class:`matplotlib.figure.Figure` objects drawn by the Agg canvas without pyplot (no
figure manager to register and close), laid out with fixed margins
(:func:`_fixed_layout`, in inches, where ``tight_layout`` measured every text with an
extra draw: 0.15 s), and written with a faster PNG compression (:data:`PNG_COMPRESS_LEVEL`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rom.atomic import atomic_path
from rom.results.impacts import first_mode_hz as scene_first_mode_hz
from rom.results.oscillation import (
    MIN_OSCILLATION_AMPLITUDE_M,
    Intervals,
    open_threshold_m,
    oscillation_intervals,
)
from rom.results.result import Result
from rom.scene import Scene

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

# Time shown before the first and after the last opening oscillation in the zoomed
# panel: a few periods of the first mode (729 Hz mounted: 1.4 ms), so lift-off and
# the settling are in view.
_ZOOM_MARGIN_S = 1.0e-3
# Zoom span when there is no opening oscillation: from lift-off, ten first-mode periods.
_ZOOM_DEFAULT_S = 12.0e-3
# Mode shapes drawn per body in plot_modes.
_MODES_PLOTTED = 5


#: zlib level of the PNGs (PIL's default 6 took 0.03 s more for the run's three plots;
#: line plots on white compress nearly as well at 1)
PNG_COMPRESS_LEVEL = 1


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def import_matplotlib() -> None:
    """Import what :func:`plot_result` draws with (``rom.api.run`` calls it ahead, in a
    thread while the core integrates: the import is 0.3 s of CPU)."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure outside pyplot (nothing registers it; drawn by Agg when saved)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in))


def _fixed_layout(fig: Figure, *, left_in: float, right_in: float, bottom_in: float,
                  top_in: float, hspace_in: float = 0.0, wspace_in: float = 0.0,
                  rows: int = 1, cols: int = 1) -> None:
    """Subplot margins and gaps in inches (what ``tight_layout`` found for the shipped
    scenes' labels, with room for wider tick labels), so no text is measured."""
    w, h = fig.get_size_inches()
    ax_w = (w - left_in - right_in - (cols - 1) * wspace_in) / cols
    ax_h = (h - bottom_in - top_in - (rows - 1) * hspace_in) / rows
    fig.subplots_adjust(left=left_in / w, right=1.0 - right_in / w, bottom=bottom_in / h,
                        top=1.0 - top_in / h, wspace=wspace_in / ax_w, hspace=hspace_in / ax_h)


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG atomically (and close it if pyplot made it)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png",
                    pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    if getattr(fig.canvas, "manager", None) is not None:  # a pyplot figure: release it
        pyplot().close(fig)
    return path


def _no_intervals_text(ax: Axes, what: str) -> None:
    ax.set_axis_off()
    ax.text(0.5, 0.5, f"{what}: no oscillation intervals above "
            f"{MIN_OSCILLATION_AMPLITUDE_M * 1e6:g} um", ha="center", va="center",
            transform=ax.transAxes, fontsize=10)


def _has_tip(res: Result) -> bool:
    return bool(np.any(np.isfinite(res.tip_lift_m)))


def _lift_curves(ax: Axes, res: Result, baseline: Result | None, sel: slice | np.ndarray
                 ) -> None:
    t_ms = res.t_s[sel] * 1e3
    ax.plot(t_ms, res.lift_m[sel] * 1e3, lw=0.8, label="reed lift at bore axis")
    if _has_tip(res):
        ax.plot(t_ms, res.tip_lift_m[sel] * 1e3, lw=0.6, alpha=0.6, label="reed tip lift")
    if res.scene.retainer.present:
        ax.plot(t_ms, res.retainer_deflection_m[sel] * 1e3, lw=0.8,
                label="retainer deflection at bore")
        ax.axhline(res.scene.retainer.lift_at_bore_m * 1e3, color="k", ls=":", lw=0.8,
                   label="max mechanical lift")
    if baseline is not None:
        b = (baseline.t_s >= res.t_s[sel][0]) & (baseline.t_s <= res.t_s[sel][-1])
        ax.plot(baseline.t_s[b] * 1e3, baseline.lift_m[b] * 1e3, "k--", lw=0.8,
                label=f"{baseline.model} model lift")
    ax.set_ylabel("lift / mm")


def _zoom_window(res: Result, opening: Intervals) -> tuple[float, float]:
    open_idx = np.flatnonzero(res.lift_m > open_threshold_m(res.scene))
    t_lift_off = float(res.t_s[open_idx[0]]) if open_idx.size else float(res.t_s[0])
    if opening.t_s.size:
        # intervals are given by their mid-times; one period either side covers their maxima
        t0 = min(t_lift_off, float(opening.t_s[0] - 1.0 / opening.freq_hz[0]))
        t1 = float(opening.t_s[-1] + 1.0 / opening.freq_hz[-1])
        return t0 - _ZOOM_MARGIN_S, t1 + _ZOOM_MARGIN_S
    return t_lift_off - _ZOOM_MARGIN_S, t_lift_off + _ZOOM_DEFAULT_S


def _lift_figure(res: Result, baseline: Result | None, opening: Intervals) -> Figure:
    """Lift over the whole run, the opening zoomed, and the pressures."""
    fig = new_figure(10, 10)
    grid = fig.add_gridspec(3, 1, height_ratios=[1.0, 0.8, 0.8])
    a1 = fig.add_subplot(grid[0])
    _lift_curves(a1, res, baseline, slice(None))
    a1.legend(loc="upper right", fontsize=8)
    a1.set_title(f"{res.scene.name} ({res.model} model)")
    a1.set_xlabel("t / ms")
    az = fig.add_subplot(grid[1])
    z0, z1 = _zoom_window(res, opening)
    sel = np.flatnonzero((res.t_s >= z0) & (res.t_s <= z1))
    if sel.size >= 2:
        _lift_curves(az, res, baseline, sel)
    amp = f"{MIN_OSCILLATION_AMPLITUDE_M * 1e6:g} um"
    note = (f"{opening.t_s.size} opening oscillation intervals above {amp}" if opening.t_s.size
            else f"no opening oscillation intervals above {amp}")
    az.set_title(f"opening, zoomed ({note})", fontsize=9)
    az.set_xlabel("t / ms")
    a2 = fig.add_subplot(grid[2], sharex=a1)
    t_ms = res.t_s * 1e3
    a2.plot(t_ms, res.dp_pa / 1e5, color="C3", label="dp = p0 - p1")
    if np.any(res.line_pressure_pa > 0):
        a2b = a2.twinx()
        a2b.plot(t_ms, (res.line_pressure_pa - res.scene.gas.ambient_pressure_pa) / 1e5,
                 color="C4", lw=0.8, alpha=0.7)
        a2b.set_ylabel("line pressure (gauge) / bar", color="C4")
    a2.set_ylabel("dp / bar", color="C3")
    a2.set_xlabel("t / ms")
    _fixed_layout(fig, left_in=0.75, right_in=0.7, bottom_in=0.55, top_in=0.4, hspace_in=0.75,
                  rows=3)
    return fig


def _mass_flow_figure(res: Result, baseline: Result | None) -> Figure:
    fig = new_figure(10, 4)
    a1 = fig.subplots()
    t_ms = res.t_s * 1e3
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
    _fixed_layout(fig, left_in=0.7, right_in=0.75, bottom_in=0.55, top_in=0.15)
    return fig


def _split(res: Result) -> tuple[Intervals, Intervals, float]:
    """Opening and closing oscillation intervals, and the time of maximum lift between."""
    iv = oscillation_intervals(res.t_s, res.lift_m, open_threshold_m(res.scene))
    t_max = float(res.t_s[int(np.argmax(res.lift_m))])
    return iv.before(t_max), iv.after(t_max), t_max


def _frequency_figure(res: Result, baseline: Result | None,
                      first_mode_hz: tuple[float, float | None]) -> Figure:
    """Opening and closing interval frequencies side by side, first modes as references."""
    opening, closing, t_max = _split(res)
    base = _split(baseline)[:2] if baseline is not None else None
    f_free, f_mounted = first_mode_hz
    fig = new_figure(12, 4.5)
    axes = fig.subplots(1, 2)
    for k, (ax, what, own) in enumerate(zip(axes, ("opening", "closing"), (opening, closing),
                                            strict=True)):
        other = base[k] if base is not None else None
        if own.t_s.size == 0 and (other is None or other.t_s.size == 0):
            _no_intervals_text(ax, what)
            continue
        if own.t_s.size:
            ax.plot(own.t_s * 1e3, own.freq_hz, "o", ms=3, label=res.model)
        if other is not None and baseline is not None and other.t_s.size:
            ax.plot(other.t_s * 1e3, other.freq_hz, "kx", ms=4, label=baseline.model)
        ax.axhline(f_free, color="C2", ls="--", lw=0.8,
                   label=f"free first mode {f_free:.0f} Hz")
        if f_mounted is not None:
            ax.axhline(f_mounted, color="C3", ls="--", lw=0.8,
                       label=f"mounted first mode {f_mounted:.0f} Hz")
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("t / ms")
        ax.set_ylabel("frequency per interval / Hz")
        ax.set_title(f"{what} (t {'<' if what == 'opening' else '>'} {t_max * 1e3:.1f} ms, "
                     "time of max lift)", fontsize=10)
        ax.legend(fontsize=8)
    fig.suptitle(f"{res.scene.name}: frequency between successive lift maxima (oscillations "
                 f"above {MIN_OSCILLATION_AMPLITUDE_M * 1e6:g} um peak to trough)", fontsize=10)
    _fixed_layout(fig, left_in=0.8, right_in=0.2, bottom_in=0.55, top_in=0.65, wspace_in=0.95,
                  cols=2)
    return fig


def plot_result(res: Result, out_dir: str | Path, baseline: Result | None = None,
                first_mode_hz: tuple[float, float | None] | None = None) -> list[Path]:
    """Write ``lift_pressure.png``, ``mass_flow.png`` and ``frequency.png``.

    Parameters
    ----------
    res : Result
    out_dir : str or Path
        Folder for the PNGs (created if missing).
    baseline : Result, optional
        Another model level (e.g. the 1D model), drawn dashed / as crosses.
    first_mode_hz : (float, float or None), optional
        Free and mounted first-mode frequency of the reed (mounted None: no retainer),
        drawn as reference lines in the frequency plot; computed from the scene with
        :func:`rom.structure.bodies.modes_summary` when not given.

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    modes = first_mode_hz if first_mode_hz is not None else scene_first_mode_hz(res.scene)
    return [save_figure(_lift_figure(res, baseline, _split(res)[0]), out / "lift_pressure.png"),
            save_figure(_mass_flow_figure(res, baseline), out / "mass_flow.png"),
            save_figure(_frequency_figure(res, baseline, modes), out / "frequency.png")]


def _normalised(shape: np.ndarray) -> np.ndarray:
    """Scaled to a largest deflection of +1 (sign chosen so the largest value is positive)."""
    i = int(np.argmax(np.abs(shape)))
    return shape / shape[i] if shape[i] != 0 else shape


def plot_modes(scene: Scene, out_dir: str | Path) -> list[Path]:
    """Write ``reed_modes.png`` and, with a flexible retainer, ``retainer_modes.png``.

    The shapes are those the transient model uses (:func:`rom.structure.bodies.build_structure`:
    the reed as mounted, the retainer clamped at its land), normalised to a largest
    deflection of 1, at most five per body.

    Parameters
    ----------
    scene : Scene
    out_dir : str or Path
        Folder for the PNGs (created if missing).

    Returns
    -------
    list of Path
    """
    from rom.structure.bodies import build_structure

    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = build_structure(scene)
    bodies = [("reed", st.reed, "reed (as mounted)")]
    if st.retainer is not None:
        bodies.append(("retainer", st.retainer, "retainer (clamped at its land)"))
    paths = []
    for name, body, title in bodies:
        s = np.linspace(body.mesh.nodes_s_m[0], body.mesh.nodes_s_m[-1], 400)
        rows = body.rows(s)
        fig, ax = plt.subplots(figsize=(9, 4.5))
        n = min(_MODES_PLOTTED, body.modes.phi.shape[1])
        for j in range(n):
            ax.plot(s * 1e3, _normalised(rows @ body.modes.phi[:, j]),
                    label=f"mode {j + 1}: {body.modes.freq_hz[j]:.0f} Hz")
        if name == "reed" and scene.retainer.present:
            ax.axvline(scene.retainer.land_length_m * 1e3, color="k", ls=":", lw=0.8,
                       label="end of retainer land (clamp)")
        ax.axvline(st.planform.bore_axis_s_m * 1e3, color="0.5", ls="--", lw=0.8,
                   label="bore axis")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("s along the reed from the valve-plate clamp / mm")
        ax.set_ylabel("deflection / largest deflection")
        ax.set_title(f"{scene.name}: mode shapes of the {title}", fontsize=10)
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(save_figure(fig, out / f"{name}_modes.png"))
    return paths
