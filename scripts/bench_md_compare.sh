#!/usr/bin/env bash
# Compare two haff binaries on the MD benchmark cases of issue 11, in one run: each case runs
# alternately on BASE and NEW, RUNS times each, and the medians of collisions per second and
# their ratio are printed (noise on a shared 2-core machine is about +-10 %; the alternation
# lets slow phases hit both binaries alike).
#
#   scripts/bench_md_compare.sh BASE_BINARY NEW_BINARY [RUNS]
#
# Build a base binary from an earlier commit with, e.g.:
#   git worktree add /tmp/haff-base <commit> && (cd /tmp/haff-base && cargo build --release -p haff-cli)
# The cases use only the grid options (--dim --phi --n --alpha --collisions-per-particle
# --warmup), which every version of `haff bench md` has.
set -euo pipefail
base=${1:?usage: bench_md_compare.sh BASE_BINARY NEW_BINARY [RUNS]}
new=${2:?usage: bench_md_compare.sh BASE_BINARY NEW_BINARY [RUNS]}
runs=${3:-3}
for b in "$base" "$new"; do
    [[ -x "$b" ]] || { echo "bench_md_compare.sh: $b is not an executable" >&2; exit 2; }
done

# d phi N timed warmup (collisions per particle, both partners counted)
cases=(
    "2 5e-4 6400 40 4"
    "3 5e-4 10000 10 4"
    "3 0.3 30000 40 4"
    "3 0.45 30000 40 4"
    "3 0.49 30000 40 4"
    "2 0.3 30000 40 4"
    "2 0.6 30000 40 4"
    "2 0.7 30000 40 4"
    "2 0.1 10000 40 4"
    "2 0.1 1000000 0.4 0.4"
    "3 0.1 10000 40 4"
    "3 0.1 1000000 0.4 0.4"
)

# Collisions per second of one run: the column headed coll/s of the data row. awk reads to
# the end (no `exit`): a reader that quits early would make haff's later lines fail with a
# broken pipe, and with `pipefail` abort the script.
rate() {
    "$1" bench md --dim "$2" --phi "$3" --n "$4" --alpha 1 \
        --collisions-per-particle "$5" --warmup "$6" |
        awk '/coll\/s/ { for (k = 1; k <= NF; k++) if ($k == "coll/s") c = k; next }
             c && !done && $1 ~ /^[23]$/ { print $c; done = 1 }'
}

median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
echo "base: $("$base" --version 2>/dev/null || echo "$base")"
echo "new:  $("$new" --version 2>/dev/null || echo "$new")"
printf '%2s %8s %8s %12s %12s %7s\n' d phi N base_coll/s new_coll/s new/base
for c in "${cases[@]}"; do
    read -r d phi n timed warmup <<<"$c"
    b_rates=()
    n_rates=()
    for ((r = 0; r < runs; r++)); do
        b_rates+=("$(rate "$base" "$d" "$phi" "$n" "$timed" "$warmup")")
        n_rates+=("$(rate "$new" "$d" "$phi" "$n" "$timed" "$warmup")")
    done
    bm=$(printf '%s\n' "${b_rates[@]}" | median)
    nm=$(printf '%s\n' "${n_rates[@]}" | median)
    awk -v d="$d" -v phi="$phi" -v n="$n" -v b="$bm" -v m="$nm" \
        'BEGIN { printf "%2s %8s %8s %12.0f %12.0f %7.2f\n", d, phi, n, b, m, m / b }'
done
