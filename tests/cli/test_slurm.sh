#!/usr/bin/env bash
# The Slurm export under a real Slurm (issue 30, class "real cluster tools"): the test starts its own
# single-node cluster on localhost (Debian's munge, slurmctld and slurmd; private ports, sockets and
# spool directories in a temporary folder; no cgroups), submits `rodpile sweep --export slurm`'s
# job array for the tiny sweep, waits for it, and checks that its aggregate equals the local
# sweep's point by point. Skipped (exit 0 with a note) where Slurm is not installed or the test
# does not run as root; scripts/setup.sh installs the packages.
# Usage: test_slurm.sh <rodpile> <source-dir>
set -u
exe="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
src="$2"
fail() {
  echo "FAIL: $*"
  exit 1
}
ok() { echo "ok: $*"; }
for b in munged mungekey slurmctld slurmd sbatch squeue; do
  command -v "$b" > /dev/null || PATH="$PATH:/usr/sbin"
  command -v "$b" > /dev/null || {
    echo "skip: $b is not installed (scripts/setup.sh installs slurmctld, slurmd, slurm-client, munge)"
    exit 0
  }
done
[ "$(id -u)" -eq 0 ] || {
  echo "skip: a private slurmd must run as root"
  exit 0
}

tmp=$(mktemp -d /tmp/rodpile_slurm.XXXXXX)
chmod 755 "$tmp"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null; done
  sleep 0.5
  for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null; done
  rm -rf "$tmp"
}
trap cleanup EXIT
cd "$tmp" || exit 1
export OMP_NUM_THREADS=1

# ---- munge with its own key and socket
mungekey -c -k "$tmp/munge.key" -b 1024 > /dev/null 2>&1 || dd if=/dev/urandom of="$tmp/munge.key" bs=1024 count=1 2> /dev/null
chmod 400 "$tmp/munge.key"
munged --force --key-file="$tmp/munge.key" --socket="$tmp/munge.sock" --pid-file="$tmp/munged.pid" \
  --log-file="$tmp/munged.log" --seed-file="$tmp/munge.seed" || fail "munged did not start: $(cat "$tmp/munged.log")"
pids+=("$(cat "$tmp/munged.pid")")

# ---- a one-node cluster: this host, all its cores, no cgroups, private ports
host=$(hostname -s)
cpus=$(nproc --all)
port=$((17000 + RANDOM % 2000))
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/log"
cat > "$tmp/slurm.conf" << EOF
ClusterName=rodpiletest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge.sock
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
ReturnToService=2
MpiDefault=none
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$tmp/slurm.conf"
slurmctld -D -f "$SLURM_CONF" > "$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$tmp/log/slurmd.out" 2>&1 &
pids+=($!)
up=0
for _ in $(seq 100); do
  if sinfo -h -o %T 2> /dev/null | grep -qE "^idle"; then
    up=1
    break
  fi
  sleep 0.2
done
[ "$up" -eq 1 ] || fail "the private cluster did not come up: $(tail -5 "$tmp/log/slurmctld.log" "$tmp/log/slurmd.log" 2> /dev/null)"
ok "single-node Slurm up ($host, $cpus CPUs, port $port)"

# ---- the tiny sweep locally, and as a Slurm job array
tiny="$src/examples/sweeps/tiny.toml"
"$exe" sweep "$tiny" --out local --progress off --no-plots > local.txt 2>&1 || fail "local sweep: $(tail -3 local.txt)"
"$exe" sweep "$tiny" --out viaslurm --export slurm > export.txt 2>&1 || fail "--export slurm: $(cat export.txt)"
mkdir -p viaslurm/slurm-logs
sbatch --wait --parsable viaslurm/sweep.slurm > sbatch.txt 2>&1 || fail "sbatch --wait: $(cat sbatch.txt)"
ok "job array $(head -1 sbatch.txt) finished"
done_points=$(grep -lsE '^  "status": "done"' viaslurm/runs/*/summary.json | wc -l)
[ "$done_points" -eq 6 ] || fail "$done_points of 6 points done under Slurm: $(cat viaslurm/slurm-logs/* | tail -5)"
"$exe" sweep --aggregate viaslurm --no-plots > agg.txt 2>&1 || fail "aggregate: $(cat agg.txt)"
for f in f_vs_mu.csv compaction.csv mu_c.csv; do
  cmp -s local/aggregate/$f viaslurm/aggregate/$f || fail "$f under Slurm differs from the local sweep's"
done
# Point by point: every final state is bitwise the local one.
for d in local/runs/*/; do
  id=$(basename "$d")
  cmp -s "$d/final.dump" "viaslurm/runs/$id/final.dump" || fail "point $id: final state differs under Slurm"
done
ok "Slurm job array equals the local sweep, point by point"
# Resubmitting a finished array does nothing but say so.
sbatch --wait viaslurm/sweep.slurm > /dev/null 2>&1 || fail "second sbatch"
grep -qs "already done" viaslurm/slurm-logs/*.out || fail "a resubmitted task did not skip its finished point"
ok "a resubmitted array skips finished points"
echo "all Slurm checks passed"
