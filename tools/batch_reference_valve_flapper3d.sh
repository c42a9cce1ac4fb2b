#!/usr/bin/env bash
# The flapper3d table of the 3.8 mm reference valve and its mesh study (issue 13 items 2
# and 4), resumable on any machine of this kind: the finished cases are saved to and
# restored from tables/batches/reference_valve_flapper3d/ (git; --save-results), so the
# same command on a new machine runs only what is missing.
#
#   bash tools/batch_reference_valve_flapper3d.sh [WORK]     (default WORK=/work/cfd3d)
#
# Run it from a checkout that stays put while it runs (e.g. `git worktree add --detach
# WORK/src`, then `bash WORK/src/tools/...`): the code it imports is that checkout's. It
# saves into the SAVED folder below (default: the checkout's tables/batches/...); commit
# that folder from the main checkout. JOBS (default 2) chains at a time for the table;
# the study's two meshes run one after the other beside it, one case at a time, niced
# (STUDY=0: without them); at the end the table is assembled with its mesh uncertainty.
set -u
here="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-/work/cfd3d}"
saved="${SAVED:-$here/tables/batches/reference_valve_flapper3d}"
export WM_PROJECT_DIR=/usr/share/openfoam OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export PYTHONPATH="$here${PYTHONPATH:+:$PYTHONPATH}"
common=(--case flapper3d --set valve.bore_diameter_m=3.8e-3
        --set valve.seat_outer_diameter_m=5.067e-3 --lifts geom:2e-5:8e-4:13
        --dp 3e4,6e4,1e5,1.4e5,2e5,3.4e5,5.5e5,9e5 --corner-cell-ratio 0.25 --max-iter 2000
        --cold-start-max-co 0.2 --chain-start-dp 6e4 --time-average-s 3e-4 --discard-s 1e-4
        --lts-mean-max-spread 0.01 --lts-mean-min-iter 1000 --timeout 172800 --retry-failed
        --name reference_valve_flapper3d)
mkdir -p "$work"
# restore once, before anything runs: the table's own restore then finds every saved case
# in place and cannot write a saved result back into a study case that is being rerun
python -c "import sys; from pathlib import Path; from rom.cfd.batch.persist import \
restore_results as r; s = Path(sys.argv[1]); print('restored', r(s, Path(sys.argv[2])) \
if s.is_dir() else 0, 'saved case(s)')" "$saved" "$work/reference_valve_flapper3d" || exit 1
study() {
  local rc worst=0 res
  for res in 0.707 0.5; do
    echo "=== $(date -u) mesh study $res"
    nice -n 5 python -m rom.cli tables build "${common[@]}" --jobs 1 --resolution "$res" \
      --out "$work/study_$res.h5" --work "$work/reference_valve_flapper3d/mesh_res$res" \
      --save-results "$saved/mesh_res$res"
    rc=$?
    echo "=== $(date -u) mesh study $res end rc=$rc"
    [ "$rc" = 0 ] || worst=$rc
  done
  return "$worst"
}
echo "=== $(date -u) code $(git -C "$here" rev-parse --short HEAD), work $work"
log="$work/table.log"
: > "$log"
python -m rom.cli tables build "${common[@]}" --jobs "${JOBS:-2}" \
  --out "$work/reference_valve_flapper3d.h5" --work "$work/reference_valve_flapper3d" \
  --save-results "$saved" > >(tee -a "$log") 2>&1 &
table_pid=$!
study_rc=0
if [ "${STUDY:-1}" != 0 ]; then
  # the study starts once the table's own restore is done (its progress bar is up)
  for _ in $(seq 600); do grep -q "CFD cases" "$log" && break; sleep 1; done
  study
  study_rc=$?
fi
wait "$table_pid"
table_rc=$?
echo "=== $(date -u) table end rc=$table_rc"
# the table with its mesh uncertainty, from what the three batches hold (runs nothing;
# also after a batch ended with unconverged points, which exits 1: the table says which)
python -m rom.cli tables build "${common[@]}" --mesh-study 0.707,0.5 --assemble-only \
  --out "$work/reference_valve_flapper3d_uncertainty.h5" \
  --work "$work/reference_valve_flapper3d" --save-results "$saved"
assemble_rc=$?
echo "=== $(date -u) table rc=$table_rc, study rc=$study_rc, assembly rc=$assemble_rc"
[ "$table_rc" = 0 ] && [ "$study_rc" = 0 ] && [ "$assemble_rc" = 0 ]
