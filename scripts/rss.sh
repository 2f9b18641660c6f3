#!/usr/bin/env bash
# Peak resident memory of the readers on large and hostile inputs (issue 9's targets):
#  1. `check` on a ~400 MB CSV (the demo case held steady for ~14 min at 10 kHz, 3 columns
#     written %.8e): peak RSS against the kept channels' f64 size (target <= 1.5x);
#  2. `inspect` on a zstd bomb (16 chunks expanding to ~3.3 GB; target <= 100 MB).
# Usage: scripts/rss.sh [WORKDIR]   (needs /usr/bin/time; builds the release binary)
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-$(mktemp -d)}
mkdir -p "$work"
cargo build --release --quiet
bin=target/release/gfmcheck
[ -x /usr/bin/time ] || { echo "skip: /usr/bin/time not installed (apt install time)"; exit 0; }

csv=$work/long.csv
if [ ! -s "$csv" ]; then
  awk -F, 'NR == 1 { print; next }
           { t = $1; p = $2; i = $3; printf "%.8e,%.8e,%.8e\n", t, p, i }
           END { for (k = 1; k <= 8300000; k++) printf "%.8e,%.8e,%.8e\n", t + k * 1e-4, p, i }' \
    fixtures/demo/insufficient_margin.csv > "$csv"
fi
rows=$(($(wc -l < "$csv") - 1))
kept_mb=$(awk -v n="$rows" 'BEGIN { printf "%.1f", 3 * 8 * n / 1e6 }')
rss_kb=$( { /usr/bin/time -f %M "$bin" check "$csv" \
  --conditions fixtures/demo/insufficient_margin.toml --format json > /dev/null || true; } 2>&1 | tail -1)
awk -v f="$(du -m "$csv" | cut -f1)" -v r="$rss_kb" -v k="$kept_mb" -v n="$rows" 'BEGIN {
  printf "check on %d MB CSV (%d rows): peak RSS %.1f MB, kept channels %.1f MB, ratio %.2f (target <= 1.5)\n",
    f, n, r / 1000, k, (r / 1000) / k }'

bomb=$work/bomb.mcap
GFMCHECK_BOMB_OUT=$bomb cargo test --release --quiet --test trace_mcap write_review_bomb \
  -- --ignored > /dev/null
rss_kb=$( { /usr/bin/time -f %M "$bin" inspect "$bomb" > /dev/null || true; } 2>&1 | tail -1)
printf 'inspect on the zstd bomb (%s bytes): peak RSS %.1f MB (target <= 100)\n' \
  "$(stat -c %s "$bomb")" "$(awk -v r="$rss_kb" 'BEGIN { print r / 1000 }')"
