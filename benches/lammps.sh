#!/usr/bin/env bash
# grains beside LAMMPS on the same packing: exports a compacted disk packing
# (`grains export lammps`), relaxes it for the same number of MD steps at rest with the
# walls held in both programs, one process each, and prints the time per step of each,
# their ratio, and the figures both print (rho, Z, mean stress) with their relative
# differences. Skips (exit 0) when `lmp` is not on PATH.
#
#   benches/lammps.sh [N] [STEPS] [SCENE OPTIONS…]
#
# Defaults: 1000 disks, 20000 steps, the built-in scene compaction compacted with MD;
# scene options given after STEPS replace `compaction` (e.g. `--scene my.toml`, or
# `biaxial --seed 2`; `--method md` is always added).
#
# Environment: GRAINS (the grains binary; default target/release/grains, built if
# missing), LMP (default lmp), OUT (the export folder; default a temporary one, removed
# at the end), LMP_NP (run LAMMPS under `mpirun -np LMP_NP`; default one serial process).
set -euo pipefail

n=${1:-1000}
steps=${2:-20000}
shift $(($# < 2 ? $# : 2))
scene=("$@")
if [[ ${#scene[@]} -eq 0 ]]; then
    scene=(compaction)
fi
lmp=${LMP:-lmp}

if ! command -v "$lmp" >/dev/null 2>&1; then
    echo "benches/lammps.sh: skipped: '$lmp' is not on PATH (install LAMMPS with its GRANULAR package)"
    exit 0
fi

root=$(cd "$(dirname "$0")/.." && pwd)
grains=${GRAINS:-$root/target/release/grains}
if [[ ! -x $grains ]]; then
    (cd "$root" && cargo build --release --quiet)
fi

if [[ -n ${OUT:-} ]]; then
    out=$OUT
    mkdir -p "$out"
else
    out=$(mktemp -d)
    trap 'rm -rf "$out"' EXIT
fi

echo "grains: compacting $n disks (${scene[*]}, MD) and relaxing $steps steps, walls held"
# Exit code 3: the compaction stopped at its cap; the files are written and the
# comparison goes on from that state.
status=0
"$grains" export lammps "${scene[@]}" -n "$n" --method md --steps "$steps" --compare \
    --threads 1 --force --out "$out" >"$out/grains.txt" || status=$?
cat "$out/grains.txt"
if [[ $status -eq 3 ]]; then
    echo "note: the compaction stopped at its cap (exit 3); comparing from that state"
elif [[ $status -ne 0 ]]; then
    exit "$status"
fi
g=$(grep '^grains relaxed:' "$out/grains.txt")

echo "LAMMPS: the same state and steps ($lmp -in in.grains)"
if [[ -n ${LMP_NP:-} ]]; then
    (cd "$out" && mpirun -np "$LMP_NP" "$lmp" -in in.grains -log log.lammps >lammps.txt)
else
    (cd "$out" && "$lmp" -in in.grains -log log.lammps >lammps.txt)
fi
l=$(grep '^lammps relaxed:' "$out/lammps.txt")
echo "$l"
loop=$(grep -m1 '^Loop time of' "$out/lammps.txt")
echo "$loop"

# field NAME LINE: the number after the word NAME.
field() { awk -v k="$1" '{ for (i = 1; i < NF; i++) if ($i == k) { print $(i + 1); exit } }' <<<"$2"; }

# Wall time per step, and CPU time per step (the machine may be shared: LAMMPS gives
# its CPU share beside its loop time, grains its process CPU time).
g_ms=$(field ms_per_step "$g")
g_cpu=$(field cpu_ms_per_step "$g")
l_s=$(awk '{ print $4 }' <<<"$loop")
l_pct=$(grep -m1 'CPU use with' "$out/lammps.txt" | awk '{ sub("%", "", $1); print $1 }')
l_ms=$(awk -v s="$l_s" -v n="$steps" 'BEGIN { printf "%.6f", 1e3 * s / n }')
l_cpu=$(awk -v s="$l_s" -v n="$steps" -v c="$l_pct" 'BEGIN { printf "%.6f", 1e3 * s * c / 100 / n }')
echo
printf '%-8s %10s %10s %10s %10s %12s %12s\n' "" rho Z p p_walls "ms/step" "CPU ms/step"
printf '%-8s %10s %10s %10s %10s %12s %12s\n' grains "$(field rho "$g")" "$(field Z "$g")" \
    "$(field p "$g")" "$(field p_walls "$g")" "$g_ms" "$g_cpu"
printf '%-8s %10s %10s %10s %10s %12s %12s\n' LAMMPS "$(field rho "$l")" "$(field Z "$l")" \
    "$(field p "$l")" "$(field p_walls "$l")" "$l_ms" "$l_cpu"
for k in rho Z p p_walls; do
    awk -v k="$k" -v a="$(field "$k" "$g")" -v b="$(field "$k" "$l")" \
        'BEGIN { printf "%-8s LAMMPS / grains - 1 = %+.2e\n", k, b / a - 1 }'
done
awk -v a="$g_ms" -v b="$l_ms" -v c="$g_cpu" -v d="$l_cpu" \
    'BEGIN { printf "time per step, LAMMPS / grains: %.2f (wall), %.2f (CPU)\n", b / a, d / c }'
