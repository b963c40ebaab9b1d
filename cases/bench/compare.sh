#!/usr/bin/env bash
# The dense-column benchmark, repose beside LIGGGHTS in one sitting (docs/performance.md):
# LIGGGHTS, repose on 1, 2, 1, 2 threads, LIGGGHTS again. Needs `liggghts` (Debian package) and
# python3; builds repose first.
#   cases/bench/compare.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r cases/bench/liggghts "$work/lig"
liggghts_once() {
  local loop
  loop=$(cd "$work/lig" && liggghts -in in.column | awk '/^Loop time/ {print $4}')
  python3 -c "print('$(date +%T) LIGGGHTS 1 process: %.2f M sphere-steps/s (loop time %s s)' % (1e4 * 5e3 / $loop / 1e6, '$loop'))"
}
liggghts_once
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
liggghts_once
