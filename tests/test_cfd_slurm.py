"""The CFD batch's ``--slurm`` path on a real Slurm: a single-node cluster started here.

The fixture starts ``munged`` on a private socket and key, then ``slurmctld`` and
``slurmd`` (Debian packages ``slurm-wlm`` and ``munge``) with a configuration in the
test's folder (``SLURM_CONF`` points the client commands at it), all as children of
this process, stopped at the end.  A two-case batch (one lift, two dp levels, the
coarse axisymmetric case) then runs with ``slurm=True``: every OpenFOAM command goes
through ``salloc``/``srun`` (foamlib ``AsyncSlurmFoamCase``), and Slurm's job
completion log must show those jobs.  Skipped, naming the reason, where Slurm cannot be
started: the packages are missing, or this is not root (``slurmd`` launches jobs as
their user).  ``tools/test.sh`` installs the packages where it can.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.batch.scheduler import run_batch

pytestmark = [pytest.mark.slurm, pytest.mark.openfoam, pytest.mark.slow]

TOOLS = ("munged", "slurmctld", "slurmd", "salloc", "srun", "sinfo")
#: seconds for the controller and the node to come up
START_TIMEOUT_S = 60.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _config(d: Path, host: str) -> str:
    return f"""ClusterName=flappertest
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort={_free_port()}
SlurmdPort={_free_port()}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={d}/munge/munge.sock
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc={d}/jobcomp.txt
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
NodeName={host} NodeAddr=127.0.0.1 CPUs={os.cpu_count() or 1} State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
"""


@pytest.fixture(scope="module")
def slurm_cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A running single-node Slurm cluster; yields its folder (``slurm.conf`` in it)."""
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        pytest.skip(f"Slurm cannot be started here: {', '.join(missing)} not on PATH "
                    "(install the Debian packages slurm-wlm and munge; tools/test.sh does "
                    "as root)")
    if os.geteuid() != 0:
        pytest.skip("Slurm cannot be started here: slurmd must run as root to launch jobs")
    # short: the munge socket's path must fit a Unix socket address (108 bytes)
    d = Path(tmp_path_factory.mktemp("slurm"))
    for sub in ("munge", "state", "spool"):
        (d / sub).mkdir()
    (d / "munge").chmod(0o711)
    key = d / "munge" / "munge.key"
    key.write_bytes(os.urandom(1024))
    key.chmod(0o600)
    conf = d / "slurm.conf"
    conf.write_text(_config(d, socket.gethostname()))
    procs: list[subprocess.Popen[bytes]] = []

    def start(args: list[str], log: str) -> None:
        out = open(d / log, "wb")  # noqa: SIM115 - closed with the process
        procs.append(subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT))

    env_before = os.environ.get("SLURM_CONF")
    os.environ["SLURM_CONF"] = str(conf)
    try:
        start(["munged", "-F", "--force", f"--socket={d}/munge/munge.sock",
               f"--key-file={key}", f"--pid-file={d}/munge/munged.pid",
               f"--seed-file={d}/munge/munge.seed"], "munged.out")
        time.sleep(0.5)
        start(["slurmctld", "-D", "-f", str(conf)], "slurmctld.out")
        start(["slurmd", "-D", "-f", str(conf)], "slurmd.out")
        t0 = time.monotonic()
        state = ""
        while time.monotonic() - t0 < START_TIMEOUT_S:
            r = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True)
            state = r.stdout.strip()
            if state == "idle":
                break
            if any(p.poll() is not None for p in procs):
                break
            time.sleep(0.5)
        if state != "idle":
            logs = "\n".join(f"--- {f.name}\n{f.read_text()[-2000:]}"
                             for f in sorted(d.glob("*.out")) + sorted(d.glob("*.log")))
            pytest.fail(f"the Slurm test cluster did not come up (sinfo: {state!r}):\n{logs}")
        yield d
    finally:
        for p in reversed(procs):  # only the daemons this fixture started
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        if env_before is None:
            os.environ.pop("SLURM_CONF", None)
        else:
            os.environ["SLURM_CONF"] = env_before


def test_two_case_batch_runs_through_a_real_slurm(slurm_cluster: Path, tmp_path: Path
                                                   ) -> None:
    if shutil.which("blockMesh") is None:
        pytest.fail("OpenFOAM v1912 is not installed (blockMesh not on PATH): install the "
                    "Debian package 'openfoam' (tools/test.sh does)")

    def make(lift: float, dp: float) -> AxisymmetricCase:
        return AxisymmetricCase(lift_m=lift, dp_pa=dp, scheme="upwind", max_iter=1500)

    t0 = time.monotonic()
    res = run_batch(make, [2e-4], [3e4, 6e4], tmp_path / "work", jobs=1, slurm=True,
                    timeout_s=900, progress=False)
    wall = time.monotonic() - t0
    cases = [r for row in res for r in row]
    assert len(cases) == 2
    for r in cases:
        assert r.converged, r.reason
    assert cases[1].mdot_kg_s > cases[0].mdot_kg_s > 0  # more dp, more flow
    # Slurm's own record: every OpenFOAM command was a job of foamlib's, and completed
    jobs = (slurm_cluster / "jobcomp.txt").read_text().splitlines()
    ours = [j for j in jobs if "Name=foamlib" in j]
    assert ours, jobs
    assert all("JobState=COMPLETED" in j for j in ours), ours
    # blockMesh and the solver of each case at least, each its own allocation
    assert len(ours) >= 4, ours
    print(f"two-case Slurm batch: {len(ours)} Slurm jobs, {wall:.1f} s")
