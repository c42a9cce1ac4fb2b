"""What a CFD case's values depend on besides its lift, dp and numerical settings.

A batch resumes by reusing every finished case whose lift, dp, case kind and provenance
(the numerical settings, :func:`rom.cfd.batch.records.case_provenance`) match. The
provenance holds no geometry and no gas state, so the same command with another bore,
reed thickness or ambient pressure (the default work folder is named after the scene,
which such an override does not change) reused the other valve's results. The identity
is a short hash of those inputs, recorded in each result (``CaseResult.identity``) and
compared on resume; a result recorded before it existed has none and is checked as
before. The 3D case's bent reed shape (``shape_s_m``, ``shape_w_m``) is in it too: it
depends on the retainer and the reed's structure, which the geometry does not hold. It
is rounded to 0.1 nm, far below any change of those inputs (a retainer 0.1 mm higher
moves it by microns) and far above the last bits a static solve may differ by between
machines, so a batch's own results keep their identity on the next machine.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

__all__ = ["case_identity"]


def case_identity(case: Any) -> str:
    """16 hex digits of the case's geometry, gas, temperature and ambient pressure; ""
    for a stand-in case without a geometry (tests).

    Parameters
    ----------
    case : CfdCase
        A case of the batch: its ``geometry`` (a dataclass, or a method returning the
        table's geometry dictionary), ``fluid``, ``T0_K`` and ``p1_pa``.
    """
    geometry = getattr(case, "geometry", None)
    if callable(geometry):
        geometry = geometry()
    elif dataclasses.is_dataclass(geometry) and not isinstance(geometry, type):
        geometry = dataclasses.asdict(geometry)
    if not isinstance(geometry, dict):
        return ""
    data = {"geometry": geometry, "fluid": getattr(case, "fluid", ""),
            "T0_K": getattr(case, "T0_K", None), "p1_pa": getattr(case, "p1_pa", None)}
    for name in ("shape_s_m", "shape_w_m"):
        if getattr(case, name, None) is not None:
            data[name] = [round(float(v), 10) + 0.0 for v in getattr(case, name)]
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
