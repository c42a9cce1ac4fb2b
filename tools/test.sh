#!/usr/bin/env bash
# The whole test suite on a fresh machine: OpenFOAM v1912 (Debian package, needed by
# the tests marked `openfoam`), the package with its test extras, the linters
# (ruff, mypy on rom/), then pytest. Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v blockMesh >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ]; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq openfoam >/dev/null
    else
        echo "tools/test.sh: OpenFOAM is missing: run 'sudo apt-get install openfoam' (tests marked openfoam need it)" >&2
    fi
fi
pip install -q -e '.[test]'
ruff check .
mypy
python -m pytest -q "$@"
