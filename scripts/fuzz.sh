#!/usr/bin/env bash
# Runs the reader fuzz targets (fuzz/fuzz_targets: csv, pscad, comtrade, mcap, campaign, mapping, model) with libFuzzer
# on the stable toolchain: RUSTC_BOOTSTRAP=1 lets cargo-fuzz pass its -Z sanitizer flags.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (default: 600 s, every target)
#
# Each target starts from fuzz/seeds/<target> plus its working corpus fuzz/corpus/<target>
# (kept between runs, not committed), with a 2 GiB RSS limit and a 10 s per-input timeout, so
# an input that uses memory without bound or hangs counts as a crash. Single allocations are
# allowed up to 8 GiB of address space (MALLOC_LIMIT_MB): mcap 0.26 reserves a string's
# declared length (up to 4 GiB, never touched) before reading it, which would otherwise stop
# the MCAP run at its first such input (see tests/trace_mcap.rs). Do not pause (SIGSTOP) a
# running target: the timeout counts wall time. Crashes are saved in
# fuzz/artifacts/<target>/; replay one with `cargo fuzz run <target> <file>` and keep it as a
# regression test of the reader. A summary line per target (runs, executions, crashes) is
# printed at the end and written to fuzz/logs/summary.txt.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
secs=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(csv pscad comtrade mcap campaign mapping model)
command -v cargo-fuzz > /dev/null || cargo install cargo-fuzz --locked
export RUSTC_BOOTSTRAP=1
mkdir -p logs
cargo fuzz build -O
: > logs/summary.txt
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  set +e
  cargo fuzz run -O "$t" "corpus/$t" "seeds/$t" -- \
    -max_total_time="$secs" -rss_limit_mb=2048 -malloc_limit_mb="${MALLOC_LIMIT_MB:-8192}" \
    -timeout=10 -print_final_stats=1 \
    -artifact_prefix="artifacts/$t/" > "logs/$t.log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "logs/$t.log" | grep -o '[0-9]*$' || echo 0)
  crashes=$(find "artifacts/$t" -type f | wc -l)
  corpus=$(find "corpus/$t" -type f | wc -l)
  line="$t: ${secs} s, ${execs:-0} executions, corpus ${corpus}, crash files ${crashes}, exit ${rc}"
  echo "$line" | tee -a logs/summary.txt
done
