#!/usr/bin/env bash
# The dense-column benchmark, repose beside LIGGGHTS and LAMMPS in one sitting
# (docs/performance.md): LIGGGHTS and LAMMPS on one process and on two (MPI), repose on 1, 2, 1, 2
# threads, then LIGGGHTS and LAMMPS again on two processes and on one. Needs `liggghts` and
# `lammps` (Debian packages; a missing one, a missing `mpirun` or a failed reference run is
# skipped with a line that says so) and python3; builds repose first.
#   cases/bench/compare.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r cases/bench/liggghts "$work/liggghts"
cp -r cases/bench/lammps "$work/lammps"
# One run of another code in its folder on `np` MPI processes: its name, its command; prints the
# throughput from the "Loop time" of its log.
reference_once() {
  local name=$1 cmd=$2 dir=$3 np=$4 loop
  if ! command -v "$cmd" >/dev/null 2>&1; then
    echo "$(date +%T) $name: '$cmd' not installed, skipped"
    return
  fi
  local run=("$cmd")
  if [ "$np" -gt 1 ]; then
    if ! command -v mpirun >/dev/null 2>&1; then
      echo "$(date +%T) $name $np processes: no mpirun, skipped"
      return
    fi
    run=(env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun -np "$np" "$cmd")
  fi
  loop=$(cd "$work/$dir" && "${run[@]}" -in in.column -log none 2>&1 | awk '/^Loop time/ {print $4}') || true
  if [ -z "$loop" ]; then
    echo "$(date +%T) $name $np process(es): the run printed no loop time, skipped"
    return
  fi
  python3 -c "print('$(date +%T) $name $np process(es): %.2f M sphere-steps/s (loop time %s s)' % (1e4 * 5e3 / $loop / 1e6, '$loop'))"
}
references() {
  for np in "$@"; do
    reference_once LIGGGHTS liggghts liggghts "$np"
    reference_once LAMMPS lmp lammps "$np"
  done
}
references 1 2
for t in 1 2 1 2; do
  target/release/repose run cases/bench/column-10k.toml --threads "$t" --out "$work/r$t" >/dev/null
  python3 - "$work/r$t/summary.json" "$t" <<'PY'
import json, sys, time
d = json.load(open(sys.argv[1]))
stages = ", ".join(f"{k} {v:.2f}" for k, v in d["stage_times"].items())
print(f"{time.strftime('%T')} repose {sys.argv[2]} thread(s): {d['sphere_steps_per_second'] / 1e6:.2f} M "
      f"sphere-steps/s, {d['memory_per_sphere']:.0f} B/sphere; stages [s]: {stages}")
PY
done
references 2 1
