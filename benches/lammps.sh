#!/usr/bin/env bash
# grains beside LAMMPS on the same packing: exports a compacted disk packing
# (`grains export lammps`), relaxes it for the same number of MD steps at rest with the
# walls held in both programs, one process each, and prints the time per step of each,
# their ratio, and the figures both print (rho, Z, mean stress) with their relative
# differences. Skips (exit 0) when `lmp` is not on PATH.
#
#   benches/lammps.sh [N] [STEPS]        defaults: 1000 disks, 20000 steps
#
# Environment: GRAINS (the grains binary; default target/release/grains, built if
# missing), LMP (default lmp), OUT (the export folder; default a temporary one, removed
# at the end), LMP_NP (run LAMMPS under `mpirun -np LMP_NP`; default one serial process).
set -euo pipefail

n=${1:-1000}
steps=${2:-20000}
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

echo "grains: compacting $n disks (scene compaction, MD) and relaxing $steps steps, walls held"
"$grains" export lammps compaction -n "$n" --method md --steps "$steps" --compare \
    --threads 1 --force --out "$out" | tee "$out/grains.txt"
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

g_ms=$(field ms_per_step "$g")
l_s=$(awk '{ print $4 }' <<<"$loop")
l_ms=$(awk -v s="$l_s" -v n="$steps" 'BEGIN { printf "%.6f", 1e3 * s / n }')
echo
printf '%-10s %12s %12s %12s %12s %14s\n' "" rho Z p p_walls "ms per step"
printf '%-10s %12s %12s %12s %12s %14s\n' grains "$(field rho "$g")" "$(field Z "$g")" \
    "$(field p "$g")" "$(field p_walls "$g")" "$g_ms"
printf '%-10s %12s %12s %12s %12s %14s\n' LAMMPS "$(field rho "$l")" "$(field Z "$l")" \
    "$(field p "$l")" "$(field p_walls "$l")" "$l_ms"
for k in rho Z p p_walls; do
    awk -v k="$k" -v a="$(field "$k" "$g")" -v b="$(field "$k" "$l")" \
        'BEGIN { printf "%-8s LAMMPS / grains - 1 = %+.2e\n", k, b / a - 1 }'
done
awk -v a="$g_ms" -v b="$l_ms" 'BEGIN { printf "time per step, LAMMPS / grains: %.2f\n", b / a }'
