"""PNG plots of a ROM run against a reference: lift overlay, frequency per interval,
spectrograms of both; the bench's work-precision plot."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rom.compare.reference import Reference
from rom.results.oscillation import oscillation_intervals
from rom.results.plots import pyplot, save_figure

#: window of the spectrograms: 4 periods of 2 kHz, near the opening oscillations' band
SPECTROGRAM_WINDOW_S = 2e-3


def plot_comparison(t_s: np.ndarray, lift_m: np.ndarray, reference: Reference,
                    out_dir: str | Path, *, open_threshold_m: float, title: str) -> list[Path]:
    """Write ``compare_lift.png``, ``compare_frequency.png`` and ``compare_spectrogram.png``.

    Parameters
    ----------
    t_s, lift_m : numpy.ndarray
        The ROM run.
    reference : Reference
    out_dir : str or Path
    open_threshold_m : float
        As for :func:`rom.compare.metrics.compare`.
    title : str
        Figure title (scene and reference names).

    Returns
    -------
    list of Path
    """
    from scipy.signal import spectrogram

    plt = pyplot()
    out = Path(out_dir)
    ref = reference
    paths = []
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.plot(t_s * 1e3, lift_m * 1e3, label="ROM")
    ax.plot(ref.t_s * 1e3, ref.lift_m * 1e3, "--", label=f"reference {ref.name}"
            + (f" (lift x {ref.lift_scale:g})" if ref.lift_scale != 1.0 else ""))
    ax.set(xlabel="t / ms", ylabel="lift at bore axis / mm", title=title)
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, out / "compare_lift.png"))

    fig, ax = plt.subplots(figsize=(10, 4.5))
    for t, x, label, style in ((t_s, lift_m, "ROM", "o"), (ref.t_s, ref.lift_m, "reference",
                                                            "x")):
        iv = oscillation_intervals(t, x, open_threshold_m)
        ax.plot(iv.t_s * 1e3, iv.freq_hz, style, label=f"{label} ({iv.t_s.size} intervals)")
    ax.set(xlabel="t / ms", ylabel="frequency per interval / Hz", title=title)
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, out / "compare_frequency.png"))

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, (t, x, label) in zip(axes, ((t_s, lift_m, "ROM"), (ref.t_s, ref.lift_m,
                                                              f"reference {ref.name}")),
                                 strict=True):
        dt = float(np.median(np.diff(t)))
        n = max(8, int(SPECTROGRAM_WINDOW_S / dt))
        # linear detrend per window: the oscillation, not the lift's rise and fall
        f, tt, sxx = spectrogram(x, fs=1.0 / dt, nperseg=min(n, x.size),
                                 noverlap=min(n, x.size) // 2, detrend="linear")
        db = 10 * np.log10(sxx + 1e-300)
        ax.pcolormesh((tt + t[0]) * 1e3, f, db, shading="auto", vmin=db.max() - 80,
                      vmax=db.max())
        ax.set(xlabel="t / ms", title=label, ylim=(0, 6000))
    axes[0].set_ylabel("frequency / Hz")
    fig.suptitle(f"{title}: spectrogram of the lift (dB)")
    paths.append(save_figure(fig, out / "compare_spectrogram.png"))
    return paths


def plot_work_precision(points: Sequence[Any], path: Path, *, title: str) -> Path:
    """Error against CPU time (the wall time of an idle machine: the kernels are single-
    threaded), log-log, one marker per fidelity, the default marked.

    Parameters
    ----------
    points : sequence of :class:`rom.compare.bench.BenchPoint`
        Each with ``name``, ``cpu_s``, ``lift_rms_error_rel`` and ``on_front``.
    path : Path
        The PNG.
    title : str

    Returns
    -------
    Path
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 6))
    # the front is over several figures (rom.compare.bench.pareto_front), so its points
    # need not be monotone in this plane: marked, not joined
    front = [p for p in points if p.on_front]
    ax.plot([p.cpu_s for p in front], [p.lift_rms_error_rel for p in front], "o", ms=11,
            mfc="none", color="0.4", label="on the front (no point as cheap and no worse "
            "in RMS lift, peak lift and retainer deflection)")
    for p in points:
        is_default = p.name == "default"
        ax.plot(p.cpu_s, p.lift_rms_error_rel, "*" if is_default else "o",
                ms=16 if is_default else 6, color="C3" if is_default else "C0")
        ax.annotate(p.name, (p.cpu_s, p.lift_rms_error_rel), fontsize=7,
                    xytext=(4, 3), textcoords="offset points")
    ax.set(xscale="log", yscale="log",
           xlabel="CPU time of the transient core / s (single-threaded: idle-machine wall time)",
           ylabel="RMS lift error / max lift (against the full-order reference)", title=title)
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8)
    return save_figure(fig, path)
