#!/usr/bin/env bash
# shellcheck disable=SC2317  # (the functions run from the EXIT trap are reachable)
# Real-scheduler test of sharded campaign audits: a throw-away one-node Slurm cluster runs
# `gfmcheck audit CAMPAIGN --shard K/4` as a 4-task job array, the four shard folders are
# merged with `gfmcheck audit --merge`, and the merge must equal a single unsharded run:
# `sort results.jsonl` byte-identical (cmp), summary.md identical, and the shards' rows a
# partition of the single run's (no row lost, none twice).
#
# What it sets up (everything under one `mktemp -d` folder, removed at the end unless
# KEEP_SLURM_TMP=1): a munge key and a munged on its own socket, a slurm.conf with this host
# (`hostname -s`) as the only node (CPUs = nproc) in partition "debug", free high ports,
# proctrack/linuxproc, task/none, no cgroups, no accounting, SlurmUser=root; slurmctld and
# slurmd run in the foreground (-D) as background jobs of this script. Every Slurm command
# gets SLURM_CONF=$tmp/slurm.conf; /etc/slurm and /etc/munge are not used.
# Debian's slurm-wlm (slurmctld, slurmd, slurm-client) and munge are installed with apt-get
# when slurmctld, slurmd, sbatch or munged is missing.
# The daemons it started are stopped by PID in an EXIT trap, on success and on failure.
#
# Usage (as root, on Debian; after `cargo build --release`):
#   scripts/slurm-array-test.sh              full test; binary: $GFMCHECK, default
#                                            <repo>/target/release/gfmcheck
#   GFMCHECK=path scripts/slurm-array-test.sh
#   scripts/slurm-array-test.sh --selftest   scheduler only, no gfmcheck: a 4-task array
#                                            whose tasks write their task id to a file
#   KEEP_SLURM_TMP=1 ...                     keep the temporary folder (configs, logs, outputs)
# Exit 0 and a "PASS" line when it holds; non-zero and a "FAIL" line (with daemon logs) if not.
set -euo pipefail

mode=full
case "${1:-}" in
  "" | --full) ;;
  --selftest) mode=selftest ;;
  -h | --help) sed -n '3,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
  *) echo "usage: $0 [--selftest]" >&2; exit 2 ;;
esac

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
GFMCHECK=${GFMCHECK:-$root/target/release/gfmcheck}
case $GFMCHECK in # absolute: the jobs run in another folder
  /*) ;;
  */*) GFMCHECK=$PWD/$GFMCHECK ;;
  *) GFMCHECK=$(command -v "$GFMCHECK" || echo "$PWD/$GFMCHECK") ;;
esac
export PATH=$PATH:/usr/local/sbin:/usr/sbin:/sbin
export LC_ALL=C
start_s=$SECONDS
narray=4

failure='' passed=''
fail() { failure="FAIL: slurm array test ($mode): $*"; echo "$failure"; exit 1; }
pass() { passed="PASS: slurm array test ($mode): $*"; exit 0; } # printed last, after the cleanup

[ "$(id -u)" = 0 ] || fail "must run as root (it installs packages and runs slurmd as root)"

if [ "$mode" = full ]; then
  echo "== gfmcheck: $GFMCHECK"
  [ -x "$GFMCHECK" ] || fail "$GFMCHECK is not an executable (cargo build --release, or set GFMCHECK)"
  "$GFMCHECK" audit --help > /dev/null 2>&1 || fail "$GFMCHECK has no working 'audit' command"
fi

# ---------------------------------------------------------------- temporary cluster folder
tmp=$(mktemp -d "${TMPDIR:-/tmp}/slurm-array-test.XXXXXX")
chmod 711 "$tmp" # munged checks that the path to its socket is searchable
tag="GFM_SLURM_TEST_TAG=$tmp" # in the environment of the daemons and jobs of this run only
munged_pid='' slurmctld_pid='' slurmd_pid='' sbatch_pid='' own_policy=

pid_alive() { # running and not a zombie
  local st
  st=$(awk '{print $3}' "/proc/$1/stat" 2> /dev/null) || return 1
  [ -n "$st" ] && [ "$st" != Z ] && [ "$st" != X ]
}

stop_pids() { # name pid...: SIGTERM, up to 10 s, then SIGKILL; reap those that are our children
  local name=$1 pid left i
  shift
  [ "$#" -gt 0 ] || return 0
  kill -TERM "$@" 2> /dev/null || true
  for ((i = 0; i < 100; i++)); do
    left=()
    for pid in "$@"; do pid_alive "$pid" && left+=("$pid"); done
    [ "${#left[@]}" -gt 0 ] || break
    sleep 0.1
  done
  if [ "${#left[@]}" -gt 0 ]; then
    echo "   $name (${left[*]}) still running 10 s after SIGTERM: SIGKILL"
    kill -KILL "${left[@]}" 2> /dev/null || true
  fi
  for pid in "$@"; do wait "$pid" 2> /dev/null || true; done
}
stop_pid() { [ -z "$2" ] || stop_pids "$1" "$2"; }

tagged_pids() { # processes whose environment carries this run's tag (slurmstepd, job steps)
  local p pid
  for p in /proc/[0-9]*; do
    pid=${p#/proc/}
    case " $$ $munged_pid " in *" $pid "*) continue ;; esac
    { tr '\0' '\n' < "$p/environ"; } 2> /dev/null | grep -qxF "$tag" && echo "$pid"
  done
  return 0
}

show_logs() {
  local f
  echo "== logs (last 40 lines each)"
  for f in "$tmp"/log/*.log "$tmp"/log/*.out "$tmp"/slurm-*.out "$tmp"/work/*.log; do
    [ -s "$f" ] || continue
    # slurmctld/slurmd -D write their log to stderr too: their .out only when the .log is empty
    case $f in */slurmctld.out | */slurmd.out) [ ! -s "${f%.out}.log" ] || continue ;; esac
    echo "---- $f"
    tail -n 40 "$f"
  done
}

cleanup() {
  local rc=$? pid i leftovers
  set +e
  trap - EXIT
  trap '' INT TERM # the cleanup runs to its end
  [ -z "$own_policy" ] || rm -f /usr/sbin/policy-rc.d
  [ "$rc" = 0 ] || show_logs
  echo "== stopping the daemons this script started"
  stop_pid sbatch "$sbatch_pid"
  if [ -n "$slurmctld_pid" ] && pid_alive "$slurmctld_pid" &&
    [ -n "$(timeout 10 squeue -h -o %i 2> /dev/null)" ]; then
    echo "   cancelling the jobs still queued or running"
    timeout 10 scancel --quiet --user=root > /dev/null 2>&1
    for ((i = 0; i < 30; i++)); do
      [ -n "$(timeout 5 squeue -h -o %i 2> /dev/null)" ] || break
      sleep 0.5
    done
  fi
  stop_pid slurmd "$slurmd_pid"
  stop_pid slurmctld "$slurmctld_pid"
  # Job steps outlive slurmd when a job could not be cancelled: they carry this run's tag.
  mapfile -t leftovers < <(tagged_pids)
  if [ "${#leftovers[@]}" -gt 0 ]; then
    for pid in "${leftovers[@]}"; do
      echo "   leftover process $pid: $(tr '\0' ' ' < "/proc/$pid/cmdline" 2> /dev/null)"
    done
    stop_pids "leftover processes" "${leftovers[@]}"
  fi
  stop_pid munged "$munged_pid"
  if [ "${KEEP_SLURM_TMP:-0}" = 1 ]; then
    echo "== kept $tmp"
  else
    rm -rf "$tmp"
  fi
  if [ "$rc" = 0 ] && [ -n "$passed" ]; then
    echo "$passed"
  else
    echo "${failure:-FAIL: slurm array test ($mode): exit $rc}"
    [ "$rc" != 0 ] || rc=1
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'failure="FAIL: slurm array test ($mode): interrupted (SIGINT)"; exit 130' INT
trap 'failure="FAIL: slurm array test ($mode): interrupted (SIGTERM)"; exit 143' TERM

mkdir -p "$tmp"/{munge,log,run,state,spool,work}
chmod 711 "$tmp/munge" # munged warns unless the socket's folder is searchable by all

# ---------------------------------------------------------------- packages
missing=()
for cmd in slurmctld slurmd sbatch sinfo scontrol squeue scancel munged; do
  command -v "$cmd" > /dev/null 2>&1 || missing+=("$cmd")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "== apt-get install slurm-wlm munge (missing: ${missing[*]})"
  command -v apt-get > /dev/null 2>&1 || fail "no apt-get to install slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  # The packages' maintainer scripts would start the system's munge/slurm services (with
  # /etc configs): forbid service starts for this install unless a policy already exists.
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d
    chmod 755 /usr/sbin/policy-rc.d
    own_policy=1
  fi
  apt_rc=0
  { apt-get update -qq && apt-get install -y -qq --no-install-recommends slurm-wlm munge; } \
    > "$tmp/log/apt.log" 2>&1 || apt_rc=$?
  [ -z "$own_policy" ] || rm -f /usr/sbin/policy-rc.d
  own_policy=
  if [ "$apt_rc" != 0 ]; then
    fail "apt-get install slurm-wlm munge failed (exit $apt_rc)"
  fi
  for cmd in "${missing[@]}"; do
    command -v "$cmd" > /dev/null 2>&1 || fail "$cmd still missing after installing slurm-wlm munge"
  done
fi
echo "== versions: $(slurmctld -V), $(munged -V 2>&1 | awk '{print $1; exit}')"

port_in_use() { # any TCP/UDP socket on that local port, v4 or v6
  local hex
  hex=$(printf ':%04X' "$1")
  cat /proc/net/tcp /proc/net/tcp6 /proc/net/udp /proc/net/udp6 2> /dev/null |
    awk -v h="$hex" 'NR > 0 && substr($2, length($2) - 4) == h { found = 1 } END { exit !found }'
}
pick_port() { # a free port in 20000..59999, not one of "$@"
  local p i
  for ((i = 0; i < 200; i++)); do
    p=$((20000 + (RANDOM * 32768 + RANDOM) % 40000))
    case " $* " in *" $p "*) continue ;; esac
    port_in_use "$p" || { echo "$p"; return 0; }
  done
  return 1
}

host=$(hostname -s)
cpus=$(nproc)
ctld_port=$(pick_port) || fail "no free port"
slurmd_port=$(pick_port "$ctld_port") || fail "no free port"
sock=$tmp/munge/munge.socket

# ---------------------------------------------------------------- munge
echo "== munge: key and munged on $sock"
if command -v mungekey > /dev/null 2>&1; then
  mungekey --create --keyfile="$tmp/munge/munge.key" --bits=1024
else
  dd if=/dev/urandom of="$tmp/munge/munge.key" bs=128 count=1 status=none
fi
chmod 400 "$tmp/munge/munge.key"
env "$tag" munged --foreground --force \
  --key-file="$tmp/munge/munge.key" --socket="$sock" \
  --pid-file="$tmp/run/munged.pid" --log-file="$tmp/log/munged.log" \
  --seed-file="$tmp/munge/munged.seed" > "$tmp/log/munged.out" 2>&1 &
munged_pid=$!
for ((i = 0; i < 100; i++)); do
  [ -S "$sock" ] && break
  pid_alive "$munged_pid" || fail "munged exited at start"
  sleep 0.1
done
[ -S "$sock" ] || fail "munged made no socket in 10 s"
if command -v munge > /dev/null 2>&1 && command -v unmunge > /dev/null 2>&1; then
  munge -S "$sock" -n | unmunge -S "$sock" > /dev/null || fail "munge credential round trip failed"
fi

# ---------------------------------------------------------------- slurm.conf
echo "== slurm.conf: node $host (CPUs=$cpus), SlurmctldPort=$ctld_port, SlurmdPort=$slurmd_port"
cat > "$tmp/slurm.conf" << EOF
# Throw-away one-node cluster of scripts/slurm-array-test.sh
ClusterName=gfmtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/run/slurmctld.pid
SlurmdPidFile=$tmp/run/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
# sbatch --wait polls after 2 s, then every 4x longer while that is < MinJobAge/2 (and < 32 s):
# 16 keeps the poll at 8 s instead of 32 s, still half the time a finished job's record is kept.
MinJobAge=16
MailProg=/bin/true
PlugStackConfig=$tmp/plugstack.conf
TmpFS=$tmp/work
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=10 State=UP
EOF
: > "$tmp/plugstack.conf"
export SLURM_CONF=$tmp/slurm.conf

# ---------------------------------------------------------------- slurmctld, slurmd
echo "== slurmctld and slurmd"
env "$tag" slurmctld -D -i -f "$SLURM_CONF" > "$tmp/log/slurmctld.out" 2>&1 &
slurmctld_pid=$!
for ((i = 0; i < 300; i++)); do
  pid_alive "$slurmctld_pid" || fail "slurmctld exited at start"
  scontrol ping 2> /dev/null | grep -q 'is UP' && break
  sleep 0.2
done
scontrol ping 2> /dev/null | grep -q 'is UP' || fail "slurmctld did not answer scontrol ping in 60 s"
env "$tag" slurmd -D -N "$host" -f "$SLURM_CONF" > "$tmp/log/slurmd.out" 2>&1 &
slurmd_pid=$!

echo "== waiting for node $host to be idle in sinfo (60 s at most)"
state=
for ((i = 0; i < 120; i++)); do
  pid_alive "$slurmd_pid" || fail "slurmd exited at start"
  pid_alive "$slurmctld_pid" || fail "slurmctld exited"
  state=$(sinfo -h -N -n "$host" -o '%t' 2> /dev/null | head -n 1) || state=
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || fail "node $host is '${state:-unknown}' after 60 s, not idle"
sinfo
echo "   cluster up after $((SECONDS - start_s)) s"

# ---------------------------------------------------------------- the array job
work=$tmp/work
q() { printf '%q' "$1"; }

submit_array() { # job script path: submit the array, wait for it; sets job_rc
  echo "== sbatch --wait --array=1-$narray $(basename "$1")"
  job_rc=0
  # In the background and waited for, so that a SIGTERM/SIGINT runs the cleanup at once.
  env "$tag" timeout 240 sbatch --wait --parsable --array="1-$narray" --partition=debug \
    --chdir="$work" --output="$tmp/slurm-%A_%a.out" "$1" > "$tmp/sbatch.out" &
  sbatch_pid=$!
  wait "$sbatch_pid" || job_rc=$?
  sbatch_pid=
  echo "   job $(head -n 1 "$tmp/sbatch.out" 2> /dev/null), sbatch exit $job_rc, $((SECONDS - start_s)) s since start"
  [ "$job_rc" != 124 ] || fail "the array job did not end within 240 s"
}

if [ "$mode" = selftest ]; then
  cat > "$tmp/selftest.sbatch" << EOF
#!/bin/bash
#SBATCH --job-name=selftest
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=00:05:00
set -euo pipefail
echo "\$SLURM_ARRAY_TASK_ID \$SLURM_ARRAY_JOB_ID \$SLURM_JOB_ID \$(hostname -s)" > $(q "$work")/task-\$SLURM_ARRAY_TASK_ID.txt
EOF
  submit_array "$tmp/selftest.sbatch"
  [ "$job_rc" = 0 ] || fail "sbatch --wait exited $job_rc"
  ids=
  for k in $(seq 1 "$narray"); do
    f=$work/task-$k.txt
    [ -s "$f" ] || fail "task $k wrote no $f"
    read -r tid ajid jid nhost < "$f"
    echo "   task-$k.txt: array task $tid of job $ajid (job id $jid) on $nhost"
    [ "$tid" = "$k" ] || fail "task-$k.txt holds task id '$tid'"
    [ "$nhost" = "$host" ] || fail "task $k ran on '$nhost', not $host"
    ids="$ids $jid"
  done
  [ "$(echo "$ids" | tr ' ' '\n' | sed '/^$/d' | sort -u | wc -l)" = "$narray" ] ||
    fail "the $narray tasks do not have distinct job ids:$ids"
  pass "$narray array tasks ran on $host in $((SECONDS - start_s)) s"
fi

echo "== gfmcheck demo --campaign"
"$GFMCHECK" demo --campaign --out "$work/campaign" > "$work/demo.log" 2>&1 ||
  fail "gfmcheck demo --campaign exited $?"
[ -d "$work/campaign" ] || fail "gfmcheck demo --campaign made no $work/campaign"
ntests=$(find "$work/campaign" -mindepth 3 -maxdepth 3 -name conditions.toml | wc -l)
[ "$ntests" -gt 0 ] || fail "the demo campaign has no <plant>/<test>/conditions.toml"
echo "   $ntests tests under $work/campaign"

cat > "$tmp/audit.sbatch" << EOF
#!/bin/bash
#SBATCH --job-name=gfm-audit
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=00:05:00
# One shard of the campaign audit. gfmcheck's exit 0/1/2/3 is the audit's verdict (all fine,
# a test failed, an input is broken, inconclusive): recorded, and the task succeeds. Anything
# else (a panic's 101, a signal) fails the task.
set -u
k=\$SLURM_ARRAY_TASK_ID
out=$(q "$work")/shard-\$k
rc=0
$(q "$GFMCHECK") audit $(q "$work/campaign") -o "\$out" --shard "\$k/$narray" \\
  > "\$out.log" 2>&1 || rc=\$?
echo "\$rc" > "\$out.rc"
echo "shard \$k/$narray (job \$SLURM_JOB_ID on \$(hostname -s)): gfmcheck audit exit \$rc"
case \$rc in 0 | 1 | 2 | 3) exit 0 ;; *) exit "\$rc" ;; esac
EOF
submit_array "$tmp/audit.sbatch"
for k in $(seq 1 "$narray"); do
  [ -f "$work/shard-$k.rc" ] || fail "shard $k recorded no exit code (did the task run?)"
  rc=$(cat "$work/shard-$k.rc")
  case $rc in 0 | 1 | 2 | 3) ;; *) fail "shard $k: gfmcheck audit exit $rc (not an audit verdict)" ;; esac
  [ -f "$work/shard-$k/results.jsonl" ] || fail "shard $k (exit $rc) wrote no shard-$k/results.jsonl"
  echo "   shard $k/$narray: gfmcheck audit exit $rc, $(wc -l < "$work/shard-$k/results.jsonl") result rows"
done
[ "$job_rc" = 0 ] || fail "sbatch --wait exited $job_rc"

echo "== gfmcheck audit --merge shard-1..$narray"
merge_rc=0
shard_dirs=()
for k in $(seq 1 "$narray"); do shard_dirs+=("$work/shard-$k"); done
"$GFMCHECK" audit --merge "${shard_dirs[@]}" -o "$work/merged" > "$work/merge.log" 2>&1 || merge_rc=$?
echo "   exit $merge_rc"
case $merge_rc in 0 | 1 | 2 | 3) ;; *) fail "gfmcheck audit --merge exited $merge_rc" ;; esac

echo "== gfmcheck audit (single run, no shards)"
single_rc=0
"$GFMCHECK" audit "$work/campaign" -o "$work/single" > "$work/single.log" 2>&1 || single_rc=$?
echo "   exit $single_rc"
case $single_rc in 0 | 1 | 2 | 3) ;; *) fail "gfmcheck audit (single) exited $single_rc" ;; esac

echo "== compare merged with single"
for d in merged single; do
  for f in results.jsonl results.csv summary.md summary.html; do
    [ -f "$work/$d/$f" ] || fail "$d/ has no $f"
  done
done
sort "$work/merged/results.jsonl" > "$work/merged.sorted.jsonl"
sort "$work/single/results.jsonl" > "$work/single.sorted.jsonl"
single_rows=$(wc -l < "$work/single/results.jsonl")
[ "$single_rows" -gt 0 ] || fail "the single run wrote no result rows"
cmp "$work/merged.sorted.jsonl" "$work/single.sorted.jsonl" ||
  { diff "$work/merged.sorted.jsonl" "$work/single.sorted.jsonl" | head -n 20 || true; fail "sorted results.jsonl differ (merged vs single)"; }
echo "   sorted results.jsonl identical ($single_rows rows)"
cmp "$work/merged/summary.md" "$work/single/summary.md" ||
  { diff "$work/merged/summary.md" "$work/single/summary.md" | head -n 20 || true; fail "summary.md differs (merged vs single)"; }
echo "   summary.md identical"
cat "$work"/shard-*/results.jsonl | sort > "$work/shards.sorted.jsonl"
cmp -s "$work/shards.sorted.jsonl" "$work/single.sorted.jsonl" ||
  fail "the shards' rows together ($(wc -l < "$work/shards.sorted.jsonl")) are not the single run's ($single_rows): a row lost or in two shards"
echo "   the $narray shards' rows are a partition of the single run's"
[ "$merge_rc" = "$single_rc" ] || fail "merge exit $merge_rc differs from the single run's $single_rc"
pass "$narray-task array audit of $ntests tests, merged, equals the single run (exit $single_rc); $((SECONDS - start_s)) s"
