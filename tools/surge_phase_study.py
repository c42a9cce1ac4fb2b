"""Which term decides whether a surge phase appears: named variants of one configuration.

    PYTHONPATH=$PWD python tools/surge_phase_study.py SCENE [--set KEY=VALUE ...]
        [--variants FILE] [--variant "NAME: KEY=VALUE KEY=VALUE"] [--only NAME,...]
        [--out DIR] [--png FILE] [--rerun]

Runs the scene ``SCENE`` with the base overrides ``--set`` and, on top of them, each
named variant's overrides, all in this one process (one kernel compilation: the
modal ROM through :func:`rom.api.run` without writing files), and prints a markdown
table: variant, the surge phases found (:mod:`rom.results.phases`), max lift, the
opening oscillation amplitude, the impacts on seat and retainer, the opening
intervals' frequency range, max dp, and where the run ends (lift, dp) and when the
reed is back on the seat.

Variants: ``--variants FILE`` (one a line, ``NAME: KEY=VALUE KEY=VALUE ...``; ``#``
starts a comment; a line ``NAME:`` with no keys is the base configuration itself),
``--variant`` (the same syntax, repeatable), or, with neither, :data:`DEFAULT_VARIANTS`.

Resumable: each variant's row goes to ``DIR/NAME.json`` and its series (time, lift,
retainer position, dp, downsampled to :data:`SERIES_DT_S`) to ``DIR/NAME.npz`` as
soon as it has run; a later call with the same scene, base and variant overrides
reads them back instead of running again (``--rerun`` runs them anyway). A run that
fails is recorded as failed with its error (no figures), not as a result. At the end
``DIR/study.json`` holds every row of this call (with ``--only``, those) and ``--png``
(default ``DIR/study.png``) shows the lift of every variant over time, one row each
(opening and whole run), with its phases shaded.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: sampling of the stored series [s] (the plot's and the landing time's resolution)
SERIES_DT_S = 2e-5

#: the plot's opening window [s]: from the surge start (valve_facts.md: about 6 ms) over
#: the published phases i-iii (the 60 bar pressure peak near 27 ms)
OPENING_WINDOW_S = (0.005, 0.040)

#: the window before the solenoid closes over which a sustained oscillation is measured [s]
LATE_WINDOW_S = 0.02

#: the study's variants when none are given: each switches off or varies one term
DEFAULT_VARIANTS: tuple[str, ...] = (
    "base:",
    "no-film: contact.squeeze_film=false",
    "film-floor-50um: contact.penetration_tolerance_m=5e-5",
    "e-0.95: contact.restitution=0.95",
    "e-0.3: contact.restitution=0.3",
    "zeta-0.005: reed.damping_ratio=0.005 retainer.damping_ratio=0.005",
    "zeta-0.04: reed.damping_ratio=0.04 retainer.damping_ratio=0.04",
    "ramp-10ms: source.solenoid_ramp_s=1e-2",
    "ramp-0.1ms: source.solenoid_ramp_s=1e-4",
    "chamber-30cc: source.chamber_volume_m3=3e-5",
    "chamber-3cc: source.chamber_volume_m3=3e-6",
    "line-x2: source.line_volume_m3=9.146e-5",
    "solenoid-x0.5: source.solenoid_area_m2=2.86e-7",
    "points-96: fidelity.contact_points=96",
    "retainer-rigid: fidelity.retainer=rigid",
    "clamp-rigid: reed.clamp_effective_length_m=0",
    "duration-0.4s: run.duration_s=0.4",
)


@dataclass(frozen=True)
class Variant:
    """A named set of ``KEY=VALUE`` overrides applied on top of the base's."""

    name: str
    overrides: tuple[str, ...]


def parse_variant(text: str) -> Variant:
    """A variant from ``"NAME: KEY=VALUE KEY=VALUE ..."``.

    Raises
    ------
    ValueError
        No name, a name that is not a plain file name, or an override without ``=``.
    """
    name, sep, rest = text.partition(":")
    name = name.strip()
    if not sep or not name:
        raise ValueError(f"variant {text!r}: expected 'NAME: KEY=VALUE ...'")
    if not all(ch.isalnum() or ch in "-_." for ch in name) or name.startswith("."):
        raise ValueError(f"variant name {name!r}: letters, digits, '-', '_' and '.' only "
                         "(it names the variant's files)")
    sets = tuple(rest.split())
    bad = [s for s in sets if "=" not in s or s.startswith("=")]
    if bad:
        raise ValueError(f"variant {name!r}: override {bad[0]!r} is not KEY=VALUE")
    return Variant(name, sets)


def read_variants(lines: Sequence[str]) -> list[Variant]:
    """Variants from lines of :func:`parse_variant` syntax (``#`` comments, blank lines).

    Raises
    ------
    ValueError
        A bad line, or two variants of one name.
    """
    out: list[Variant] = []
    for line in lines:
        text = line.split("#", 1)[0].strip()
        if text:
            out.append(parse_variant(text))
    names = [v.name for v in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"variant names must be unique: {', '.join(dup)} repeated")
    return out


def run_key(scene: str, base: Sequence[str], variant: Variant) -> str:
    """What a stored row was run with (a later call reuses it only if equal)."""
    text = json.dumps([scene, list(base), variant.name, list(variant.overrides)])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def landing_time_s(t_s: np.ndarray, lift_m: np.ndarray, seat_points: np.ndarray,
                   equal_m: float) -> float | None:
    """First time after the maximum lift from which the reed stays on the seat (seat
    contact or lift at most ``equal_m``, the phase detector's criterion) to the end;
    None if it is not on the seat at the end."""
    on = (np.asarray(seat_points) > 0) | (np.asarray(lift_m) <= equal_m)
    i_max = int(np.argmax(lift_m))
    if not on[-1]:
        return None
    off = np.flatnonzero(~on[i_max:])
    k = i_max + (int(off[-1]) + 1 if off.size else 0)
    return float(t_s[k]) if k < t_s.size else None


def sustained_oscillation(res: Any, late_s: float = LATE_WINDOW_S) -> tuple[float, float]:
    """Whether the reed oscillates all through the open period.

    Returns the share of the time from lift-off (lift above the summary's open
    threshold) to the solenoid's closing (``source.solenoid_open_s +
    solenoid_duration_s``; the time of maximum lift without a rig) that oscillation
    intervals (:func:`rom.results.oscillation.oscillation_intervals`, the summary's)
    cover, and their largest amplitude over the last ``late_s`` before it [m] (0 when
    none): a decaying opening oscillation leaves it near 0, a sustained one does not.
    """
    from rom.results.oscillation import open_threshold_m, oscillation_intervals

    t, lift = res.t_s, res.lift_m
    thr = open_threshold_m(res.scene)
    up = np.flatnonzero(lift > thr)
    if up.size == 0:
        return 0.0, 0.0
    t_off = float(t[up[0]])
    src = res.scene.source
    if src.kind == "test_rig":
        t_end = src.solenoid_open_s + src.solenoid_duration_s
    elif src.kind == "surge":
        t_end = src.surge_start_s + src.surge_rise_s + src.surge_hold_s
    else:
        t_end = float(t[int(np.argmax(lift))])
    t_end = min(t_end, float(t[-1]))
    if t_end <= t_off:
        return 0.0, 0.0
    iv = oscillation_intervals(t, lift, thr)
    inside = (iv.t_s >= t_off) & (iv.t_s <= t_end)
    share = float(np.sum(1.0 / iv.freq_hz[inside])) / (t_end - t_off)
    late = inside & (iv.t_s >= t_end - late_s)
    return min(share, 1.0), float(np.max(iv.amplitude_m[late])) if np.any(late) else 0.0


def row_of(summary: dict[str, Any], res: Any) -> dict[str, Any]:
    """The table's figures of one run (:func:`rom.api.run`'s summary and result)."""
    from rom.results.oscillation import open_threshold_m, oscillation_intervals
    from rom.results.phases import criteria_of

    t, lift = res.t_s, res.lift_m
    i_max = int(np.argmax(lift))
    iv = oscillation_intervals(t, lift, open_threshold_m(res.scene)).before(float(t[i_max]))
    e = criteria_of(res).equal_m
    land = landing_time_s(t, lift, res.seat_contact_points, e)
    f_open = [float(f) for f in iv.freq_hz]
    share, late = sustained_oscillation(res)
    return {
        "status": "ok",
        "phases": summary["phases"],
        "max_lift_m": summary["max_lift_m"],
        "opening_amplitude_m": float(np.max(iv.amplitude_m)) if iv.amplitude_m.size else 0.0,
        "opening_intervals": len(f_open),
        "opening_frequency_hz": [min(f_open), max(f_open)] if f_open else [],
        "seat_impacts": summary["seat_impacts"],
        "retainer_impacts": summary["retainer_impacts"],
        "max_dp_pa": summary["max_dp_pa"],
        "end_lift_m": float(lift[-1]),
        "end_dp_pa": float(res.dp_pa[-1]),
        "landing_s": land,
        "duration_s": float(t[-1]),
        "equal_m": e,
        "oscillating_share": share,
        "late_amplitude_m": late,
        "energy_residual_rel": summary.get("energy_residual_rel"),
        "notes": [str(n) for k in ("energy_notes", "extrapolation_notes", "table_mismatches")
                  for n in summary.get(k, [])],
    }


def series_of(res: Any) -> dict[str, np.ndarray]:
    """Time, lift, retainer position and dp, every ``SERIES_DT_S``."""
    t = res.t_s
    step = max(1, int(round(SERIES_DT_S / (t[1] - t[0])))) if t.size > 1 else 1
    top = res.scene.retainer.lift_at_bore_m + res.retainer_deflection_m
    return {"t_s": t[::step], "lift_m": res.lift_m[::step],
            "retainer_m": top[::step], "dp_pa": res.dp_pa[::step]}


def _phases_text(phases: list[dict[str, Any]]) -> str:
    return ", ".join(f"{p['name']}: {p['start_s'] * 1e3:.1f}-{p['end_s'] * 1e3:.1f}"
                     for p in phases) or "none"


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """The study's table: one line per row (``name`` plus :func:`row_of`'s keys, or a
    ``status`` other than ``ok`` and an ``error``)."""
    head = ("| variant | overrides | phases (ms) | max lift / mm | opening amplitude / um "
            "| opening intervals | opening f / Hz | oscillating share / late amplitude um "
            "| impacts seat/retainer | max dp / bar "
            "| end lift / um | end dp / bar | on seat from / ms |")
    lines = [head, "|" + "---|" * head.count(" | ") + "---|"]
    for r in rows:
        ov = " ".join(r.get("overrides", [])) or "(base)"
        if r.get("status") != "ok":
            lines.append(f"| {r['name']} | {ov} | FAILED: {r.get('error', '')} |"
                         + " |" * 10)
            continue
        f = r["opening_frequency_hz"]
        fr = f"{f[0]:.0f}-{f[1]:.0f}" if f else "-"
        land = "-" if r["landing_s"] is None else f"{r['landing_s'] * 1e3:.1f}"
        lines.append(
            f"| {r['name']} | {ov} | {_phases_text(r['phases'])} | {r['max_lift_m'] * 1e3:.3f} "
            f"| {r['opening_amplitude_m'] * 1e6:.1f} | {r['opening_intervals']} | {fr} "
            f"| {r['oscillating_share']:.2f} / {r['late_amplitude_m'] * 1e6:.1f} "
            f"| {r['seat_impacts']}/{r['retainer_impacts']} | {r['max_dp_pa'] / 1e5:.3f} "
            f"| {r['end_lift_m'] * 1e6:.1f} | {r['end_dp_pa'] / 1e5:.3f} "
            f"| {land} |")
    return "\n".join(lines)


_PHASE_COLOURS = {"i": "tab:blue", "ii": "tab:cyan", "iii": "tab:green",
                  "iv": "tab:olive", "v": "tab:orange", "vi": "tab:red"}


def plot_study(rows: Sequence[dict[str, Any]], series: dict[str, dict[str, np.ndarray]],
               path: Path, title: str, opening_s: tuple[float, float] = OPENING_WINDOW_S
               ) -> Path:
    """Lift over time of every variant, one row each: the opening (``opening_s``) on the
    left, the whole run on the right; the phases shaded and named."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "ok" and r["name"] in series]
    n = max(1, len(ok))
    fig, axes = plt.subplots(n, 2, figsize=(14, 1.55 * n + 0.9), sharey=True, squeeze=False,
                             gridspec_kw={"width_ratios": [1.0, 1.4]})
    for (a0, a1), r in zip(axes, ok, strict=False):
        s = series[r["name"]]
        t_ms = s["t_s"] * 1e3
        for ax in (a0, a1):
            for p in r["phases"]:
                ax.axvspan(p["start_s"] * 1e3, p["end_s"] * 1e3,
                           color=_PHASE_COLOURS[p["name"]], alpha=0.2, lw=0)
            ax.plot(t_ms, s["retainer_m"] * 1e3, color="0.6", lw=0.6)
            ax.plot(t_ms, s["lift_m"] * 1e3, color="k", lw=0.6)
            ax.tick_params(labelsize=7)
        a0.set_xlim(opening_s[0] * 1e3, opening_s[1] * 1e3)
        a1.set_xlim(0.0, float(t_ms[-1]))
        for p in r["phases"]:
            for ax in (a0, a1):
                lo, hi = ax.get_xlim()
                a, b = max(p["start_s"] * 1e3, lo), min(p["end_s"] * 1e3, hi)
                if b <= a:
                    continue  # the phase lies outside this panel
                mid = 0.5 * (a + b)
                ax.text(mid, 0.03, p["name"], ha="center", va="bottom", fontsize=8,
                        color=_PHASE_COLOURS[p["name"]], transform=ax.get_xaxis_transform())
        a0.set_ylabel("lift / mm", fontsize=7)
        a0.set_title(r["name"], fontsize=8, loc="left")
        a1.set_title(" ".join(r.get("overrides", [])) or "(base)", fontsize=7, loc="left")
    for ax in axes[len(ok):].flat:
        ax.set_visible(False)
    axes[-1][0].set_xlabel("t / ms (opening)", fontsize=8)
    axes[-1][1].set_xlabel("t / ms (whole run)", fontsize=8)
    fig.suptitle(title + "\nblack: bore-axis lift; grey: retainer at the bore axis; "
                 "shaded: phases i (blue), ii (cyan), iii (green), iv (olive), v (orange), "
                 "vi (red)", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def run_variant(scene: str, base: Sequence[str], v: Variant
                ) -> tuple[dict[str, Any], dict[str, np.ndarray] | None]:
    """One variant's row and series; a failed solve or a refused scene gives a row with
    ``status`` "failed" and its ``error`` (the study goes on with the next)."""
    from rom import api
    from rom.errors import SolveFailed

    row: dict[str, Any] = {"name": v.name, "overrides": list(v.overrides)}
    try:
        out = api.run(scene, overrides=[*base, *v.overrides], write=False)
    except (SolveFailed, ValueError) as ex:
        return {**row, "status": "failed", "error": f"{type(ex).__name__}: {ex}"}, None
    return {**row, **row_of(out.summary, out.result)}, series_of(out.result)


def study(scene: str, base: Sequence[str], variants: Sequence[Variant], out_dir: Path,
          rerun: bool = False) -> tuple[list[dict[str, Any]], dict[str, dict[str, np.ndarray]]]:
    """Rows and series of every variant, read back where stored with the same key."""
    from rom.atomic import write_json

    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    series: dict[str, dict[str, np.ndarray]] = {}
    for v in variants:
        key = run_key(scene, base, v)
        jf, nf = out_dir / f"{v.name}.json", out_dir / f"{v.name}.npz"
        if not rerun and jf.exists():
            stored = json.loads(jf.read_text())
            if stored.get("key") == key and (stored.get("status") != "ok" or nf.exists()):
                rows.append(stored)
                if nf.exists():
                    with np.load(nf) as z:
                        series[v.name] = {k: z[k] for k in z.files}
                print(f"  {v.name}: stored", file=sys.stderr, flush=True)
                continue
        print(f"  {v.name}: running {' '.join(v.overrides) or '(base)'}", file=sys.stderr,
              flush=True)
        row, s = run_variant(scene, base, v)
        row["key"] = key
        if s is not None:
            tmp = out_dir / f".{v.name}.tmp.npz"
            np.savez(tmp, **s)
            tmp.replace(nf)
            series[v.name] = s
        write_json(jf, row)
        rows.append(row)
    return rows, series


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="base override (every variant has it)")
    ap.add_argument("--variants", type=Path, help="file of variants, one a line")
    ap.add_argument("--variant", action="append", default=[], help="'NAME: KEY=VALUE ...'")
    ap.add_argument("--only", default="", help="comma-separated variant names to run")
    ap.add_argument("--out", type=Path, default=Path("out/surge_phase_study"))
    ap.add_argument("--png", type=Path)
    ap.add_argument("--rerun", action="store_true", help="run stored variants again")
    a = ap.parse_args(argv)
    try:
        lines = a.variants.read_text().splitlines() if a.variants else []
        variants = read_variants([*lines, *a.variant] if lines or a.variant
                                 else list(DEFAULT_VARIANTS))
        if a.only:
            want = [n.strip() for n in a.only.split(",") if n.strip()]
            missing = [n for n in want if n not in {v.name for v in variants}]
            if missing:
                raise ValueError(f"--only: no variant named {', '.join(missing)}")
            variants = [v for v in variants if v.name in want]
        for s in a.set:
            if "=" not in s:
                raise ValueError(f"--set {s!r} is not KEY=VALUE")
    except (OSError, ValueError) as ex:
        print(f"error: {ex}", file=sys.stderr)
        return 2
    rows, series = study(a.scene, a.set, variants, a.out, a.rerun)
    from rom.atomic import write_json
    write_json(a.out / "study.json", {"scene": a.scene, "base_overrides": list(a.set),
                                      "rows": rows})
    png = plot_study(rows, series, a.png or a.out / "study.png",
                     f"{a.scene}; base: {' '.join(a.set) or '(none)'}")
    print(markdown_table(rows))
    print(f"\nwrote {a.out / 'study.json'}, {png}")
    return 1 if any(r.get("status") != "ok" for r in rows) else 0


if __name__ == "__main__":
    raise SystemExit(main())
