"""Comparison against references: the importer and the metrics on known answers."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from rom.compare.metrics import compare
from rom.compare.reference import Reference, ReferenceError, read_reference

DT = 1e-5


def _ref(t, x, mdot=None) -> Reference:
    return Reference(name="r", t_s=t, lift_m=x, mdot_kg_s=mdot)


def _bump(t, t_open=0.006, t_close=0.1, x_max=0.6e-3):
    """A smooth lift: sin^2 rise over 4 ms, hold, sin^2 fall over 4 ms."""
    rise = np.clip((t - t_open) / 4e-3, 0, 1)
    fall = np.clip((t_close - t) / 4e-3, 0, 1)
    return x_max * np.sin(0.5 * np.pi * np.minimum(rise, fall)) ** 2


def test_a_shifted_curve_gives_its_shift_as_timing_error() -> None:
    t = np.arange(0.0, 0.12, DT)
    shift = 0.5e-3
    c = compare(t, _bump(t, 0.006 + shift, 0.1 + shift), np.zeros_like(t), _ref(t, _bump(t)),
                open_threshold_m=6e-6)
    # crossings are sample times: exact to one sample
    assert c.opening_time_error_s == pytest.approx(shift, abs=DT)
    assert c.closing_time_error_s == pytest.approx(shift, abs=DT)
    assert c.peak_lift_error_rel == pytest.approx(0.0, abs=1e-12)


def test_timing_errors_are_undefined_where_the_window_cuts_the_open_period() -> None:
    """Open at the window's first sample (a reference from mid-surge, --from) or at its
    last: no opening or closing crossing there. Both sides gave the window's edge and a
    timing error of exactly 0 that proved nothing (review finding)."""
    t = np.arange(0.0, 0.12, DT)
    late = t >= 0.05  # from mid-surge to past the closing
    c = compare(t[late], _bump(t[late], 0.007, 0.1005), np.zeros(late.sum()),
                _ref(t[late], _bump(t[late])), open_threshold_m=6e-6)
    assert np.isnan(c.opening_time_error_s)
    assert c.closing_time_error_s == pytest.approx(0.5e-3, abs=DT)
    assert c.window_s == (t[late][0], t[late][-1])
    early = t <= 0.05
    c = compare(t[early], _bump(t[early], 0.0065), np.zeros(early.sum()),
                _ref(t[early], _bump(t[early])), open_threshold_m=6e-6)
    assert np.isnan(c.closing_time_error_s)
    assert c.opening_time_error_s == pytest.approx(0.5e-3, abs=DT)


def test_rms_of_a_known_offset_and_peak_error() -> None:
    t = np.arange(0.0, 0.12, DT)
    x = _bump(t)
    c = compare(t, x + 6e-6, np.zeros_like(t), _ref(t, x), open_threshold_m=6e-6)
    assert c.lift_rms_error_rel == pytest.approx(6e-6 / 0.6e-3, rel=1e-9)
    assert c.peak_lift_error_rel == pytest.approx(0.01, rel=1e-9)


def test_rms_weighs_time_not_samples() -> None:
    """A reference sampled 100 times more densely over its first half (as an adaptive
    FSI is around its impacts) and a ROM off by 6 um over the second half only: the RMS
    is the time average, sqrt(6e-6^2 / 2), not the sample average (which would give
    about a tenth of it). The trapezoid's ramp across the one interval where the offset
    starts is the only deviation: under 1e-3 relative here."""
    dense = np.arange(0.0, 0.06, DT / 100)
    sparse = np.arange(0.06, 0.12 + DT / 2, DT)
    tr = np.concatenate([dense, sparse])
    xr = _bump(tr)
    t = np.arange(0.0, 0.12 + DT / 2, DT / 100)
    x = _bump(t) + np.where(t >= 0.06, 6e-6, 0.0)
    c = compare(t, x, np.zeros_like(t), _ref(tr, xr), open_threshold_m=6e-6)
    expected = 6e-6 / np.sqrt(2.0) / xr.max()
    assert c.lift_rms_error_rel == pytest.approx(expected, rel=1e-3)
    by_samples = 6e-6 * np.sqrt(sparse.size / tr.size) / xr.max()
    assert by_samples < 0.2 * expected


def test_time_rms_needs_two_increasing_times() -> None:
    from rom.compare.metrics import time_rms

    assert time_rms(np.array([0.0, 2.0]), np.array([3.0, 3.0])) == pytest.approx(3.0)
    for t in (np.array([1.0]), np.array([0.0, 0.0])):
        with pytest.raises(ValueError, match="two strictly increasing times"):
            time_rms(t, np.ones(t.size))


def test_chirp_interval_frequencies_and_their_error() -> None:
    """A chirp on a lift: the interval analysis follows its frequency; a ROM 2 % faster
    in time has 2 % higher frequencies per interval."""
    t = np.arange(0.0, 0.05, DT)
    f0, f1, t_end = 1000.0, 3000.0, 0.05
    phase = 2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / t_end * t**2)
    x = 0.4e-3 + 20e-6 * np.cos(phase)
    fast = 1.02
    phase_rom = 2 * np.pi * (f0 * fast * t + 0.5 * (f1 - f0) / t_end * fast * t**2)
    x_rom = 0.4e-3 + 20e-6 * np.cos(phase_rom)
    c = compare(t, x_rom, np.zeros_like(t), _ref(t, x), open_threshold_m=1e-6)
    # each interval: instantaneous frequency f0 + (f1 - f0) t / t_end, 2 % up; the nearest
    # ROM interval lies within half an interval in time, whose frequency differs by at
    # most (f1 - f0)/t_end * T/2 / f ~ 2e-3; peaks refined to a fraction of a sample
    assert c.interval_frequency_error_rel == pytest.approx(0.02, abs=3e-3)


def test_mass_error_of_a_scaled_mass_flow() -> None:
    t = np.arange(0.0, 0.12, DT)
    mdot = 1e-2 * _bump(t) / 0.6e-3
    c = compare(t, _bump(t), 1.05 * mdot, _ref(t, _bump(t), mdot), open_threshold_m=6e-6)
    assert c.mass_error_rel == pytest.approx(0.05, rel=1e-9)


def test_csv_round_trip_with_units_and_scale(tmp_path) -> None:
    t = np.linspace(0.0, 0.02, 201)
    x = 0.5e-3 * np.sin(np.pi * t / 0.02)
    p = tmp_path / "meas.csv"
    rows = "\n".join(f"{a * 1e3:.17g},{b * 1e3:.17g},{c * 1e3:.17g}"
                     for a, b, c in zip(t, x, x, strict=True))
    p.write_text("# laser vibrometer\nt [ms],lift [mm],mdot\n" + rows + "\n")
    ref = read_reference(p, units={"mdot": "g/s"}, lift_scale=0.83)
    np.testing.assert_allclose(ref.t_s, t, rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(ref.lift_m, 0.83 * x, rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(ref.mdot_kg_s, x, rtol=1e-15, atol=1e-18)  # g/s -> kg/s
    assert ref.retainer_lift_m is None and ref.lift_scale == 0.83


def test_a_units_option_against_a_declared_unit_is_refused(tmp_path) -> None:
    """The file's unit won over a contradicting --units silently (review finding)."""
    p = tmp_path / "m.csv"
    p.write_text("t [s],lift [mm]\n0,1\n1,2\n")
    with pytest.raises(ReferenceError, match="declares unit 'mm', --units gives 'um'"):
        read_reference(p, units={"lift": "um"})
    assert read_reference(p, units={"lift": "mm"}).lift_m[-1] == pytest.approx(2e-3)


def test_hdf5_units_stored_as_fixed_length_bytes(tmp_path) -> None:
    """h5py writes np.bytes_ attributes as fixed-length strings; they were refused as
    "unknown unit b's'" (review finding)."""
    p = tmp_path / "b.h5"
    with h5py.File(p, "w") as f:
        f["t"] = np.array([0.0, 1.0])
        f["t"].attrs["units"] = np.bytes_("s")
        f["lift"] = np.array([0.0, 0.1])
        f["lift"].attrs["units"] = np.bytes_("mm")
    assert read_reference(p).lift_m[-1] == pytest.approx(1e-4)


def test_hdf5_reference_with_units_attributes(tmp_path) -> None:
    p = tmp_path / "fsi.h5"
    with h5py.File(p, "w") as f:
        f["t"] = np.array([0.0, 1.0, 2.0])
        f["t"].attrs["units"] = "ms"
        f["lift"] = np.array([0.0, 0.1, 0.2])
        f["lift"].attrs["units"] = "mm"
        f.attrs["wall_time_s"] = 3600.0
    ref = read_reference(p)
    assert ref.t_s[-1] == pytest.approx(2e-3) and ref.lift_m[-1] == pytest.approx(2e-4)
    assert ref.wall_time_s == 3600.0


@pytest.mark.parametrize("text, message", [
    ("t [s],mdot [g/s]\n0,1\n1,2\n", "missing column 'lift'"),
    ("t [s],lift [mm]\n0,1\n0,2\n", "must increase strictly"),
    ("t [s],lift [inch]\n0,1\n1,2\n", "unknown unit 'inch'"),
    ("t [s],lift [mm]\n0,1\n1,nan\n", "NaN or inf"),
    ("t [s],lift\n0,1\n1,2\n", "has no unit"),
    ("t [s],lift [mm],speed [m/s]\n0,1,1\n1,2,1\n", "unknown column 'speed'"),
    # the last of two columns was kept silently (review finding)
    ("t [s],lift [mm],lift [um]\n0,1,1\n1,2,2\n", "column 'lift' appears twice"),
])
def test_bad_reference_files_are_clear_errors(tmp_path, text, message) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ReferenceError, match=message):
        read_reference(p)


def test_compare_command_against_a_run_of_the_same_scene(tmp_path, capsys) -> None:
    """A reference made from the ROM's own run: every error is zero (to the CSV digits)."""
    from rom.cli import main

    args = ["--set", "run.duration_s=0.02"]
    assert main(["run", *args, "--no-plots", "--out", str(tmp_path / "run")]) == 0
    with h5py.File(tmp_path / "run" / "result.h5") as f:
        t, x, m = (f["series"][k][()] for k in ("t_s", "lift_m", "mdot_kg_s"))
    (tmp_path / "ref.csv").write_text("t [s],lift [m],mdot [kg/s]\n" + "\n".join(
        f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(t, x, m, strict=True)) + "\n")
    rc = main(["compare", "--result", str(tmp_path / "run" / "result.h5"), "--reference",
               str(tmp_path / "ref.csv"), "--json", str(tmp_path / "c.json"), "--out",
               str(tmp_path / "cmp")])
    assert rc == 0
    got = json.loads((tmp_path / "c.json").read_text())
    for key in ("peak_lift_error_rel", "lift_rms_error_rel", "opening_time_error_s",
                "mass_error_rel"):
        assert abs(got[key]) < 1e-12, key
    # 20 ms: the valve is still open at the window's end, so there is no closing to compare
    # (it was 0 for any run that ends open: both sides gave the last sample)
    assert got["closing_time_error_s"] is None or np.isnan(got["closing_time_error_s"])
    assert sorted(p.name for p in (tmp_path / "cmp").iterdir()) == [
        "compare_frequency.png", "compare_lift.png", "compare_spectrogram.png"]
    assert main(["compare", "--reference", "no-such-reference"]) == 2
    assert "neither a file nor a shipped reference" in capsys.readouterr().err


def test_reference_from_cuts_every_series() -> None:
    from rom.compare.reference import reference_from

    t = np.linspace(0.0, 1e-3, 11)
    ref = Reference(name="r", t_s=t, lift_m=t * 2, mdot_kg_s=t * 3, force_n=t * 4,
                    wall_time_s=5.0)
    cut = reference_from(ref, 5e-4)
    np.testing.assert_array_equal(cut.t_s, t[5:])
    np.testing.assert_array_equal(cut.lift_m, 2 * t[5:])
    np.testing.assert_array_equal(cut.force_n, 4 * t[5:])
    assert cut.p0_pa is None and cut.wall_time_s == 5.0
    with pytest.raises(ReferenceError, match="nothing to compare from"):
        reference_from(ref, 2e-3)
