"""The stop request of a running solver (rom.cfd.commands.set_stop_now)."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

from foamlib import FoamFile

from rom.cfd.commands import set_stop_now

CONTROL_DICT = """FoamFile
{
    version     2.0;
    format      ascii;
    class       dictionary;
    location    "system";
    object      controlDict;
}
application     rhoSimpleFoam;
startFrom       latestTime;
stopAt          endTime;
endTime         2000;
writeInterval   100;
runTimeModifiable true;
"""


def test_stop_request_replaces_the_file_whole(tmp_path: Path) -> None:
    # A solver re-reading the controlDict must see the old file or the new one, never a
    # partial one: the new text arrives by rename (a new inode), not by writing in place.
    system = tmp_path / "system"
    system.mkdir()
    path = system / "controlDict"
    path.write_text(CONTROL_DICT)
    inode_before = os.stat(path).st_ino
    set_stop_now(SimpleNamespace(path=tmp_path))
    assert os.stat(path).st_ino != inode_before
    cd = FoamFile(path)
    assert cd["stopAt"] == "writeNow"
    assert cd["application"] == "rhoSimpleFoam"
    assert cd["endTime"] == 2000
    assert sorted(p.name for p in system.iterdir()) == ["controlDict"]


FV_SOLUTION = """FoamFile
{
    version     2.0;
    format      ascii;
    class       dictionary;
    location    "system";
    object      fvSolution;
}
PIMPLE
{
    nCorrectors 2;
    maxCo 0.2;
}
"""


def test_the_courant_switch_replaces_fvsolution_whole(tmp_path: Path) -> None:
    # The cold start's Courant number goes back to the case's while the solver runs: the
    # edit was made in place (truncate, write), the race the stop request had crashed on
    # (a review finding); now by rename, as the stop request.
    from rom.cfd.commands import set_max_co

    system = tmp_path / "system"
    system.mkdir()
    path = system / "fvSolution"
    path.write_text(FV_SOLUTION)
    inode_before = os.stat(path).st_ino
    set_max_co(SimpleNamespace(path=tmp_path), 0.5)
    assert os.stat(path).st_ino != inode_before
    fv = FoamFile(path)
    assert fv["PIMPLE", "maxCo"] == 0.5 and fv["PIMPLE", "nCorrectors"] == 2
    assert sorted(p.name for p in system.iterdir()) == ["fvSolution"]
