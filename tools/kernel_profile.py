"""Where the transient core's time goes, function by function (Linux ``perf`` and numba).

    python tools/kernel_profile.py [SCENE] [--repeat N] [--set KEY=VALUE ...] [--top K]

Runs the scene's compiled kernel (:func:`rom.transient.expint.integrate`) N times under
``perf record`` and prints each compiled function's share of the samples and its CPU
milliseconds per run, with the libraries the kernel calls (LAPACK for the contact basis,
libm). Why a tool of its own: numba's machine code lives in anonymous memory that perf
cannot name, so the kernel is compiled afresh in this process (numba's cache off: a
minute or two) and every compiled function's address is written to
``/tmp/perf-<pid>.map``, the file perf reads for JIT code. A function inlined into its
caller (``inline="always"``, e.g. the contact loads into the right-hand side) counts in
the caller. A benchmark, not a test: it asserts nothing. Needs ``perf`` (Debian
``linux-perf``); on a machine shared with other work the shares are steadier than the
milliseconds.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_CHILD = "FLAPPER_KERNEL_PROFILE_CHILD"
_FREQ_HZ = 4000


def _short(mangled: str) -> str:
    """``rom.transient.kernel.rhs`` from numba's mangled symbol (the name's parts are
    length-prefixed; the type signature after them is dropped)."""
    m = re.match(r"(?:cfunc\.)?_ZN(.*)", mangled)
    if not m:
        return mangled
    rest, parts = m.group(1), []
    while rest and rest[0].isdigit():
        n = re.match(r"\d+", rest)
        assert n is not None
        k = int(n.group(0))
        rest = rest[len(n.group(0)):]
        parts.append(rest[:k])
        rest = rest[k:]
        if rest.startswith("B") or rest.startswith("E"):
            break
    return ".".join(parts) or mangled


def child(scene_name: str, sets: list[str], repeat: int) -> None:
    """Compile, write the perf map, integrate ``repeat`` times (run under perf)."""
    from rom.scene.files import load_scene, parse_override
    from rom.transient import expint as kn
    from rom.transient.assembly import assemble

    scene = load_scene(scene_name)
    if sets:
        scene = scene.with_changes(dict(parse_override(s) for s in sets))
    asm = assemble(scene)
    run = scene.run

    def args(duration_s: float) -> tuple:
        return (asm.y0, 0.0, duration_s, run.output_interval_s, run.rtol, asm.atol,
                run.max_step_s, 0.0, asm.par, asm.st, asm.fl, asm.gs, asm.src)

    kn.integrate(*args(run.output_interval_s))
    entries = []
    for cres in kn.integrate.overloads.values():
        lib = cres.library
        engine = lib._codegen._engine  # numba internals: where the machine code is
        for fn in lib._final_module.functions:
            if not fn.is_declaration:
                addr = engine.get_function_address(fn.name)
                if addr:
                    entries.append((addr, _short(fn.name)))
    entries.sort()
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
        for k, (addr, name) in enumerate(entries):
            size = entries[k + 1][0] - addr if k + 1 < len(entries) else 1 << 16
            fh.write(f"{addr:x} {max(size, 1):x} {name}\n")
    print(f"PROFILE-START {time.process_time():.6f}", file=sys.stderr, flush=True)
    c0 = time.process_time()
    for _ in range(repeat):
        kn.integrate(*args(run.duration_s))
    cpu = (time.process_time() - c0) / repeat
    print(f"PROFILE-CPU-PER-RUN {cpu:.6f}", file=sys.stderr, flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", default="discharge-60bar")
    ap.add_argument("--repeat", type=int, default=20, help="kernel runs profiled (>= 1)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--top", type=int, default=30, help="rows printed")
    a = ap.parse_args()
    if a.repeat < 1:
        ap.error(f"--repeat {a.repeat}: allowed >= 1")
    if os.environ.get(_CHILD):
        child(a.scene, a.set, a.repeat)
        return
    perf = shutil.which("perf")
    if perf is None:
        raise SystemExit("kernel_profile: `perf` not found (Debian package linux-perf)")
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "perf.data"
        env = {**os.environ, _CHILD: "1", "NUMBA_DISABLE_CACHE": "1",
               "NUMBA_CACHE_DIR": str(Path(tmp) / "numba")}
        cmd = [perf, "record", "-q", "-F", str(_FREQ_HZ), "-o", str(data), sys.executable,
               __file__, a.scene, "--repeat", str(a.repeat),
               *(x for s in a.set for x in ("--set", s))]
        print(f"compiling the kernel afresh, then {a.repeat} runs of {a.scene} under perf ...",
              file=sys.stderr)
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"kernel_profile: the profiled run failed ({proc.returncode}):\n"
                             f"{proc.stderr[-3000:]}")
        m = re.search(r"PROFILE-CPU-PER-RUN ([0-9.]+)", proc.stderr)
        cpu_run = float(m.group(1)) if m else float("nan")
        # samples by symbol and library; compile-time samples are in Python and LLVM
        rep = subprocess.run([perf, "report", "-i", str(data), "--no-children", "--stdio",
                              "-F", "sample,dso,sym", "--sort", "dso,sym"],
                             capture_output=True, text=True, check=True).stdout
    rows = []
    for line in rep.splitlines():
        m = re.match(r"\s*(\d+)\s+(\S.*?)\s+\[\.\]\s+(.*)$", line)
        if m:
            rows.append((int(m.group(1)), m.group(2).strip(), m.group(3).strip()))
    kernel_libs = ("[JIT]", "openblas", "libm.so", "lapack")
    mine = [(n, dso, sym) for n, dso, sym in rows if any(k in dso for k in kernel_libs)]
    total = sum(n for n, _, _ in mine)
    if total == 0:
        raise SystemExit("kernel_profile: no samples in the kernel (perf map not read?)")
    ms_per_sample = 1e3 / _FREQ_HZ / a.repeat
    print(f"{a.scene}: {cpu_run * 1e3:.1f} ms CPU per run (process clock), "
          f"{total * ms_per_sample:.1f} ms sampled in the kernel and its libraries, "
          f"{a.repeat} runs")
    print(f"{'share':>7} {'ms/run':>7}  function (library)")
    for n, dso, sym in sorted(mine, reverse=True)[:a.top]:
        lib = "" if dso.startswith("[JIT]") else f"  ({Path(dso).name})"
        print(f"{100 * n / total:6.1f}% {n * ms_per_sample:7.2f}  {sym}{lib}")


if __name__ == "__main__":
    main()
