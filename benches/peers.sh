#!/usr/bin/env bash
# Side by side on one disk packing at rest: grains' CD and MD steps, rapier2d's and
# LAMMPS's, in one sitting, the programs run in turn (grains, rapier, LAMMPS, grains,
# ...) so that a machine whose load changes affects all alike.
#
#   benches/peers.sh [--runs R] [--grains BIN] [--rapier BIN] [--stiffness K]
#                    [--lammps-steps S] PACKING [-- RAPIER-OPTIONS]
#
# PACKING is a file in the format of the shared peer packings (`N Lx phi Ly`, then
# `x y r` per disk). Runs (a) `BIN bench --packing PACKING --stiffness K --json`
# (default BIN target/release/grains; skipped with a message if that binary has no
# `bench` subcommand; K, MD's kn/p0, default 1e3, the shared packings' own), (b) the
# rapier2d peer of benches/peers/rapier2d (built in release if missing; options after
# `--` are passed to it, see its --help), (c) when `lmp` is on PATH (or LMP names it),
# LAMMPS on the same packing as `grains export lammps --packing` writes it (MD at
# kn/p0 = K, μ = 0.5 between grains as in grains' MD row, walls held, S steps, default
# 2000), each R times (default 3), and prints for each the median over the runs of its
# ms per step, its contacts and contact points, and the ratios. All on one thread.
# Uses jq if present, grep and sed if not.
#
# The ms per step grains and rapier print is their own median over their timed steps,
# LAMMPS's its loop time over its steps; the table gives the median of those over the
# runs (and the smallest, a quieter machine's figure).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
runs=3
grains="$root/target/release/grains"
rapier_dir="$here/peers/rapier2d"
rapier="$rapier_dir/target/release/rapier2d-peer"
packing=""
rapier_args=()
stiffness=1e3
lammps_steps=2000
lmp="${LMP:-lmp}"

usage() { sed -n '2,17p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }

while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --runs) runs="${2:?--runs needs a value}"; shift 2 ;;
    --grains) grains="${2:?--grains needs a value}"; shift 2 ;;
    --rapier) rapier="${2:?--rapier needs a value}"; shift 2 ;;
    --stiffness) stiffness="${2:?--stiffness needs a value}"; shift 2 ;;
    --lammps-steps) lammps_steps="${2:?--lammps-steps needs a value}"; shift 2 ;;
    --) shift; rapier_args=("$@"); break ;;
    -*) echo "peers.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) [ -z "$packing" ] || { echo "peers.sh: one packing file only" >&2; exit 2; }
       packing="$1"; shift ;;
  esac
done
[ -n "$packing" ] || { echo "peers.sh: no packing file given (see --help)" >&2; exit 2; }
[ -r "$packing" ] || { echo "peers.sh: $packing: cannot read" >&2; exit 2; }
case "$runs" in ''|*[!0-9]*|0) echo "peers.sh: --runs takes a whole number >= 1" >&2; exit 2 ;; esac
case "$lammps_steps" in ''|*[!0-9]*|0) echo "peers.sh: --lammps-steps takes a whole number >= 1" >&2; exit 2 ;; esac

# The first value of KEY (at any depth) in a JSON object on stdin; empty if absent.
field() {
  local key="$1"
  if command -v jq >/dev/null 2>&1; then
    jq -r --arg k "$key" 'first(.. | objects | select(has($k)) | .[$k]) // empty' 2>/dev/null || true
  else
    grep -o "\"$key\" *: *\(\"[^\"]*\"\|[-0-9.eE+a-z]*\)" | head -n 1 |
      sed 's/^[^:]*: *//; s/^"//; s/"$//' || true
  fi
}
# The first of several keys present.
first_field() {
  local json="$1" k v; shift
  for k in "$@"; do
    v="$(printf '%s' "$json" | field "$k")"
    if [ -n "$v" ]; then printf '%s' "$v"; return; fi
  done
}
# Median and minimum of numbers, one per line.
median() { sort -g | awk '{v[NR]=$1} END {if (NR==0) exit; if (NR%2) print v[(NR+1)/2]; else print (v[NR/2]+v[NR/2+1])/2}'; }
minimum() { sort -g | head -n 1; }

# (a) grains, if it has a `bench` subcommand.
have_grains=0
if [ ! -x "$grains" ]; then
  echo "peers.sh: $grains not found (cargo build --release): grains skipped" >&2
elif ! "$grains" bench --help >/dev/null 2>&1; then
  echo "peers.sh: $grains has no \`bench\` subcommand (grains bench --packing FILE): grains skipped" >&2
else
  have_grains=1
fi

# (b) the rapier peer, built if missing.
if [ ! -x "$rapier" ]; then
  echo "peers.sh: building the rapier2d peer (a few minutes) ..." >&2
  cargo build --release --quiet --manifest-path "$rapier_dir/Cargo.toml"
  rapier="$rapier_dir/target/release/rapier2d-peer"
fi

# grains' figures for one situation (rest-frictionless or rest-friction), CD on one
# thread: from its JSON (`rows[].situation`, `rows[].cd[]` with `threads`) with jq,
# from the lines it writes on stderr (`... SITUATION CD 1 thread(s): P points,
# S sweeps/step (...), X ms/step ...`) without.
grains_fig() {
  local json="$1" err="$2" sit="$3" key="$4" line
  if command -v jq >/dev/null 2>&1; then
    printf '%s' "$json" | jq -r --arg s "$sit" --arg k "$key" \
      'first(.rows[]? | select(.situation == $s) | .cd[]? | select(.threads == 1) | .[$k]) // empty' 2>/dev/null || true
  else
    line="$(printf '%s\n' "$err" | grep -F " $sit CD 1 thread(s):" | head -n 1)" || true
    case "$key" in
      ms_per_step) printf '%s' "$line" | sed -n 's/.* \([0-9.eE+-]*\) ms\/step.*/\1/p' ;;
      contact_points) printf '%s' "$line" | sed -n 's/.*: \([0-9.]*\) points.*/\1/p' ;;
      sweeps_per_step) printf '%s' "$line" | sed -n 's/.* \([0-9.]*\) sweeps\/step.*/\1/p' ;;
    esac
  fi
}

# grains' MD figure at rest with friction, one thread: from its JSON
# (`rows[].md[]`) with jq, from its line on stderr (`... rest-friction MD 1
# thread(s): P points, X ns per particle-step, Y ms/step`) without.
grains_md_fig() {
  local json="$1" err="$2" key="$3" line
  if command -v jq >/dev/null 2>&1; then
    printf '%s' "$json" | jq -r --arg k "$key" \
      'first(.rows[]? | select(.situation == "rest-friction") | .md[]? | select(.threads == 1) | .[$k]) // empty' 2>/dev/null || true
  else
    line="$(printf '%s\n' "$err" | grep -F " rest-friction MD 1 thread(s):" | head -n 1)" || true
    case "$key" in
      ms_per_step) printf '%s' "$line" | sed -n 's/.* \([0-9.eE+-]*\) ms\/step.*/\1/p' ;;
      contact_points) printf '%s' "$line" | sed -n 's/.*: \([0-9.]*\) points.*/\1/p' ;;
    esac
  fi
}

# (c) LAMMPS, if installed (needs grains for the export).
have_lmp=0
if ! command -v "$lmp" >/dev/null 2>&1; then
  echo "peers.sh: '$lmp' is not on PATH (LAMMPS with its GRANULAR package): LAMMPS skipped" >&2
elif [ "$have_grains" = 0 ]; then
  echo "peers.sh: LAMMPS needs grains' export: LAMMPS skipped" >&2
else
  have_lmp=1
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
if [ "$have_lmp" = 1 ]; then
  "$grains" export lammps --packing "$packing" --method md --stiffness "$stiffness" \
    --friction 0.5 --steps "$lammps_steps" --threads 1 --force --out "$tmp/lmp" >"$tmp/export.txt" 2>&1 || {
    echo "peers.sh: grains export lammps failed:" >&2; cat "$tmp/export.txt" >&2; exit 1; }
fi
r_ms=(); r_json=""; l_ms=(); l_pairs=""
for ((k = 1; k <= runs; k++)); do
  if [ "$have_grains" = 1 ]; then
    "$grains" bench --packing "$packing" --threads 1 --stiffness "$stiffness" --json \
      >"$tmp/g$k.json" 2>"$tmp/g$k.err" || {
      echo "peers.sh: grains bench failed:" >&2; cat "$tmp/g$k.err" >&2; exit 1; }
  fi
  r_json="$("$rapier" "$packing" ${rapier_args[@]+"${rapier_args[@]}"})"
  r_ms+=("$(first_field "$r_json" ms_per_step_median)")
  if [ "$have_lmp" = 1 ]; then
    (cd "$tmp/lmp" && "$lmp" -in in.grains -log none >"$tmp/l$k.txt" 2>&1) || {
      echo "peers.sh: LAMMPS failed:" >&2; tail -n 20 "$tmp/l$k.txt" >&2; exit 1; }
    # "Loop time of T on 1 procs for S steps with N atoms"
    l_ms+=("$(awk '/^Loop time of/ { printf "%.6f", 1e3 * $4 / $9; exit }' "$tmp/l$k.txt")")
    l_pairs="$(awk '/^Total # of neighbors/ { print $NF; exit }' "$tmp/l$k.txt")"
  fi
  echo "peers.sh: run $k of $runs done" >&2
done

# grains is compared in the situation of rapier's friction: frictionless, or with the
# friction of grains' frictional situation (0.5 between particles, none with walls).
mu="$(first_field "$r_json" friction)"
if awk -v m="$mu" 'BEGIN { exit !(m == 0) }'; then sit=rest-frictionless; else sit=rest-friction; fi
if [ "$have_grains" = 1 ] && [ "$sit" = rest-friction ] && ! awk -v m="$mu" 'BEGIN { exit !(m == 0.5) }'; then
  echo "peers.sh: rapier ran at friction $mu, grains' frictional situation is at 0.5" >&2
fi

printf '%s\n' "packing: $packing ($runs runs each, alternating; friction $mu)"
printf '%-36s %9s %10s %9s %14s\n' program "ms/step" "(fastest)" contacts "solver passes"
g_med=""
if [ "$have_grains" = 1 ]; then
  g_ms=()
  for ((k = 1; k <= runs; k++)); do
    g_ms+=("$(grains_fig "$(cat "$tmp/g$k.json")" "$(cat "$tmp/g$k.err")" "$sit" ms_per_step)")
  done
  g_med="$(printf '%s\n' "${g_ms[@]}" | median)"
  g_min="$(printf '%s\n' "${g_ms[@]}" | minimum)"
  g_json="$(cat "$tmp/g$runs.json")"; g_err="$(cat "$tmp/g$runs.err")"
  printf '%-36s %9.3f %10.3f %9.0f %14s\n' "grains $(first_field "$g_json" version) CD $sit" \
    "$g_med" "$g_min" "$(grains_fig "$g_json" "$g_err" "$sit" contact_points)" \
    "$(printf '%.0f sweeps' "$(grains_fig "$g_json" "$g_err" "$sit" sweeps_per_step)")"
fi
r_med="$(printf '%s\n' "${r_ms[@]}" | median)"
r_min="$(printf '%s\n' "${r_ms[@]}" | minimum)"
printf '%-36s %9.3f %10.3f %9s %14s\n' "rapier2d-f64 $(first_field "$r_json" version)" \
  "$r_med" "$r_min" "$(first_field "$r_json" contacts)" "$(first_field "$r_json" substeps) substeps"
gm_med=""
if [ "$have_grains" = 1 ]; then
  gm_ms=()
  for ((k = 1; k <= runs; k++)); do
    gm_ms+=("$(grains_md_fig "$(cat "$tmp/g$k.json")" "$(cat "$tmp/g$k.err")" ms_per_step)")
  done
  gm_med="$(printf '%s\n' "${gm_ms[@]}" | median)"
  gm_min="$(printf '%s\n' "${gm_ms[@]}" | minimum)"
  printf '%-36s %9.3f %10.3f %9.0f %14s\n' "grains $(first_field "$g_json" version) MD mu=0.5 kn/p0=$stiffness" \
    "$gm_med" "$gm_min" "$(grains_md_fig "$g_json" "$g_err" contact_points)" "1 force pass"
fi
l_med=""
if [ "$have_lmp" = 1 ]; then
  l_med="$(printf '%s\n' "${l_ms[@]}" | median)"
  l_min="$(printf '%s\n' "${l_ms[@]}" | minimum)"
  l_ver="$(grep -m1 -o 'LAMMPS ([0-9]* [A-Za-z]* [0-9]*' "$tmp/l1.txt" || true)"
  l_ver="${l_ver:+$l_ver)}"; l_ver="${l_ver:-LAMMPS}"
  printf '%-36s %9.3f %10.3f %9s %14s\n' "$l_ver MD mu=0.5" "$l_med" "$l_min" \
    "${l_pairs:-?}" "1 force pass"
fi
if [ -n "$g_med" ] && [ -n "$r_med" ]; then
  awk -v g="$g_med" -v r="$r_med" 'BEGIN { if (g > 0) printf "ratio grains CD / rapier (ms per step): %.2f\n", g / r }'
fi
if [ -n "$gm_med" ] && [ -n "$l_med" ]; then
  awk -v g="$gm_med" -v l="$l_med" 'BEGIN { if (g > 0) printf "ratio LAMMPS / grains MD (ms per step): %.2f\n", l / g }'
fi
if [ "$have_lmp" = 1 ]; then
  echo "(LAMMPS contacts: its neighbour pairs, touching or not; grains' MD: its contact points)"
fi
printf 'rapier: CPU %s ms per step (wall %s), %s of its %s contacts touching, walls %s,\n' \
  "$(first_field "$r_json" cpu_ms_per_step_median)" "$(first_field "$r_json" ms_per_step_median)" \
  "$(first_field "$r_json" touching_contacts)" "$(first_field "$r_json" contacts)" \
  "$(first_field "$r_json" walls)"
printf '        wall stress %s p0, max displacement %s (length units of the file)\n' \
  "$(first_field "$r_json" wall_stress)" "$(first_field "$r_json" max_displacement)"
