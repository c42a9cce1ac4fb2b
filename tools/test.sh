#!/usr/bin/env bash
# The whole test suite on a fresh machine: OpenFOAM v1912 (Debian package, needed by
# the tests marked `openfoam`), Slurm and munge (Debian packages slurm-wlm and munge,
# for the tests marked `slurm`, which start a single-node cluster), the package with its
# test extras, the linters (ruff, mypy on rom/), then pytest. Arguments go to pytest.
# Where a package cannot be installed (not root), the tests that need it say why:
# openfoam-marked tests fail, slurm-marked tests skip naming what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
missing=()
command -v blockMesh >/dev/null 2>&1 || missing+=(openfoam)
command -v slurmctld >/dev/null 2>&1 || missing+=(slurm-wlm)
command -v munged >/dev/null 2>&1 || missing+=(munge)
if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ]; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
    else
        echo "tools/test.sh: missing ${missing[*]}: run 'sudo apt-get install ${missing[*]}' (tests marked openfoam and slurm need them)" >&2
    fi
fi
pip install -q -e '.[test]'
ruff check .
mypy
python -m pytest -q "$@"
