#!/usr/bin/env bash
# Benchmark of `gfmcheck audit` (issue 12 target: 1,000 traces over 20 condition sets in
# ≤ 10 s on a 2-core machine). Generates the synthetic campaign, audits it cold (no cache),
# then again with --force (every OCP from the disk cache), then a plain rerun (every row kept),
# and prints the closing lines (wall time and the read / bound / classify / render split).
# Usage: benches/audit_campaign.sh [TESTS] [CONDITION_SETS]   (defaults 1000 20)
set -euo pipefail
cd "$(dirname "$0")/.."
tests=${1:-1000}
sets=${2:-20}
cargo build --release --quiet
bin=target/release/gfmcheck
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" demo --campaign --out "$work/campaign" --tests "$tests" --condition-sets "$sets" --plants 4 >/dev/null
for run in cold "force (disk cache)" "rerun (unchanged)"; do
  flags=()
  [[ $run == force* ]] && flags=(--force)
  echo "== $run"
  start=$(date +%s.%N)
  CI=true "$bin" audit "$work/campaign" -o "$work/out" --format json "${flags[@]}" 2>&1 >/dev/null | tail -2 | head -1 || true
  awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "wall %.2f s\n", b - a }'
done
