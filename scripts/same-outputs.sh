#!/usr/bin/env bash
# Compares what two builds write, byte for byte: the commit BASE against the working tree.
#
#   scripts/same-outputs.sh BASE [--quick]
#
# - `case.resolved.toml` of every shipped case (cases/**/*.toml) and every good fixture
#   (crates/repose-case/tests/fixtures/good), from a run stopped at its first step;
# - what `repose check` prints for every bad fixture (crates/repose-case/tests/fixtures/bad);
# - `summary.json` of every example case (cases/examples), wall times, thread count, stage
#   times and the build aside, and its `states.csv` (written every 0.05 s by an `[output]` table
#   the script adds where the case has none): one case of each lab test and a plain run;
# - `states.csv` of cases/bench/funnel-700.toml shortened to 1.0 s (skipped with --quick).
#
# Both builds are release builds without link-time optimisation (the same code as the release
# profile, sooner), in target/same-outputs/. Exit 0 when everything matches, 1 with the list of
# what differs.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

if [ $# -lt 1 ]; then
  sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
base=$(git rev-parse --verify "$1^{commit}")
quick=0
[ "${2:-}" = "--quick" ] && quick=1

work="$root/target/same-outputs"
mkdir -p "$work"
export CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16
export CARGO_TARGET_DIR="$work/target"

# The base's source, checked out on its own (a detached worktree, made anew).
src="$work/base-src"
git worktree remove --force "$src" >/dev/null 2>&1 || rm -rf "$src"
git worktree prune
git worktree add --detach --quiet "$src" "$base"
trap 'git -C "$root" worktree remove --force "$src" >/dev/null 2>&1 || true' EXIT

echo "== building base ${base:0:9}"
(cd "$src" && cargo build --release --locked -q -p repose --bin repose)
cp "$CARGO_TARGET_DIR/release/repose" "$work/repose-base"
echo "== building the working tree"
cargo build --release --locked -q -p repose --bin repose
cp "$CARGO_TARGET_DIR/release/repose" "$work/repose-new"

out="$work/out"
rm -rf "$out"
mkdir -p "$out/base" "$out/new"
differ=()

# Runs both builds with the same arguments (an output folder OUT/<which>/<name>).
both() {
  local name=$1
  shift
  for which in base new; do
    local dir="$out/$which/$name"
    mkdir -p "$dir"
    "$work/repose-$which" "${@//@OUT@/$dir/run}" >"$dir/stdout" 2>"$dir/stderr" || echo "exit $?" >>"$dir/stderr"
  done
}

# Compares one file of both builds' runs.
same() {
  local name=$1 file=$2
  local a="$out/base/$name/$file" b="$out/new/$name/$file"
  if [ ! -e "$a" ] && [ ! -e "$b" ]; then
    return
  fi
  if ! cmp -s "$a" "$b"; then
    differ+=("$name: $file")
  fi
}

# summary.json without what depends on the machine, the moment or the build.
strip_summary() {
  python3 - "$1" <<'EOF'
import json, sys
p = sys.argv[1]
s = json.load(open(p))
for k in ["wall_time", "sphere_steps_per_second", "stage_times", "threads", "resumed_at",
          "version", "build"]:
    s.pop(k, None)
json.dump(s, open(p + ".stripped", "w"), indent=1)
EOF
}

# A copy of CASE beside it (so its relative paths hold), with `simulation.duration` set to
# DURATION when given and an [output] states table when the case has none.
variant() {
  local case=$1 tag=$2 duration=$3
  local copy
  copy="$(dirname "$case")/.same-outputs-$tag-$(basename "$case")"
  python3 - "$case" "$copy" "$duration" <<'EOF'
import re, sys
case, copy, duration = sys.argv[1:]
text = open(case).read()
if duration:
    text, n = re.subn(r'(?m)^duration\s*=\s*"?[^"\n#]*"?', f'duration = "{duration}"', text, count=1)
    assert n == 1, f"{case}: no duration line"
if not re.search(r'(?m)^\[output\]', text):
    text += '\n[output]\nstates = { every = 0.05, file = "states.csv" }\n'
open(copy, "w").write(text)
EOF
  echo "$copy"
}

echo "== resolved cases"
mapfile -t resolved < <(ls cases/*/*.toml crates/repose-case/tests/fixtures/good/*.toml)
for case in "${resolved[@]}"; do
  name="resolved-$(echo "$case" | tr '/' '_')"
  both "$name" run "$case" --out @OUT@ --stop-at 0 -q
  same "$name" run/case.resolved.toml
  same "$name" stderr
done

echo "== bad fixtures"
for case in crates/repose-case/tests/fixtures/bad/*.toml; do
  name="bad-$(basename "$case")"
  both "$name" check "$case"
  same "$name" stdout
  same "$name" stderr
done

copies=()
echo "== example runs"
for case in cases/examples/*.toml; do
  name="example-$(basename "$case" .toml)"
  copy=$(variant "$case" example "")
  copies+=("$copy")
  both "$name" run "$copy" --out @OUT@ -q --threads 2
  for which in base new; do
    f="$out/$which/$name/run/summary.json"
    [ -e "$f" ] && strip_summary "$f"
  done
  same "$name" run/summary.json.stripped
  same "$name" run/states.csv
  same "$name" stdout
done

if [ $quick = 0 ]; then
  echo "== funnel-700, shortened to 1.0 s"
  copy=$(variant cases/bench/funnel-700.toml short "1.0 s")
  copies+=("$copy")
  both funnel-700 run "$copy" --out @OUT@ -q --threads 2
  same funnel-700 run/states.csv
fi
rm -f "${copies[@]}"

if [ ${#differ[@]} -eq 0 ]; then
  echo "same outputs: base ${base:0:9} and the working tree write the same bytes"
  exit 0
fi
echo "different outputs (base ${base:0:9} against the working tree; both in $out):"
printf '  %s\n' "${differ[@]}"
exit 1
