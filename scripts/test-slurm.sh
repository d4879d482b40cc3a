#!/usr/bin/env bash
# `make test-slurm`: a sweep's job array (`dexlfd sweep --engine slurm --emit`) submitted for
# real to a single-node Slurm cluster that this script starts in a temporary folder (munged,
# slurmctld and slurmd from Debian's packages, on ports 16817/16818, stopped at the end), then
# checked against the same sweep on the local pool: every run finished, the same metrics per
# seed (all columns but the timings), and the comparison written by --compare-only.
set -euo pipefail

BIN=${DEXLFD_BIN:-target/release/dexlfd}
BIN=$(realpath "$BIN")
for tool in munged slurmctld slurmd sbatch sinfo; do
  command -v "$tool" >/dev/null || { echo "error: $tool not found (make test-slurm installs slurmctld, slurmd, slurm-client, munge)"; exit 1; }
done

WORK=$(mktemp -d)
SL="$WORK/slurm"
mkdir -p "$SL/state" "$SL/spool"
stop() {
  for p in slurmd slurmctld munged; do
    [ -f "$SL/$p.pid" ] && kill "$(cat "$SL/$p.pid")" 2>/dev/null || true
  done
  sleep 1
  rm -rf "$WORK"
}
trap stop EXIT

HOST=$(hostname -s)
cat > "$SL/slurm.conf" <<EOF
ClusterName=dexlfd-test
SlurmctldHost=$HOST
SlurmUser=$(id -un)
SlurmdUser=root
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$SL/munge.socket
StateSaveLocation=$SL/state
SlurmdSpoolDir=$SL/spool
SlurmctldPidFile=$SL/slurmctld.pid
SlurmdPidFile=$SL/slurmd.pid
SlurmctldLogFile=$SL/slurmctld.log
SlurmdLogFile=$SL/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$HOST CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$SL/slurm.conf"
munged --force -S "$SL/munge.socket" --pid-file "$SL/munged.pid" --log-file "$SL/munged.log" --seed-file "$SL/munge.seed"
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 60); do
  sinfo -h -o %T 2>/dev/null | grep -q idle && break
  sleep 1
done
sinfo -h -o %T | grep -q idle || { echo "error: the Slurm node did not come up"; tail -n 20 "$SL"/*.log; exit 1; }
echo "slurm: single-node cluster up ($(sinfo -h -o '%D node, %c CPUs, partition %P'))"

cd "$WORK"
export DEXLFD_DATA_DIR="$WORK"
cat > small.toml <<EOF
cycles = 20
episodes_per_cycle = 2
batches_per_cycle = 3
test_episodes = 3
[ddpg]
hidden = [8]
batch_size = 16
EOF
sweep() {
  cat > "$1.toml" <<EOF
out = "$1"
tasks = ["point-reach"]
methods = ["her", "her+gdp"]
seeds = [0, 1]
epochs = 2
train_config = "small.toml"
stage_epochs = 1
EOF
}
sweep local
sweep slurm
"$BIN" sweep --config local.toml --parallel 2 >/dev/null
"$BIN" sweep --config slurm.toml --engine slurm --emit sweep.sbatch
sbatch --wait sweep.sbatch || { echo "error: the array failed"; tail -n 20 slurm/slurm/*.out slurm/point-reach/*/train.log; exit 1; }
"$BIN" sweep --config slurm.toml --compare-only >/dev/null
[ -f slurm/point-reach/compare/comparison.json ] || { echo "error: no comparison"; exit 1; }

fail=0
for run in her-s0 her-s1 her+gdp-s0 her+gdp-s1; do
  # Every column but the timings (*_secs).
  keep() { python3 -c 'import csv,sys
rows=list(csv.reader(open(sys.argv[1])))
cols=[i for i,n in enumerate(rows[0]) if not n.endswith("_secs")]
print("\n".join(",".join(r[i] for i in cols) for r in rows))' "$1"; }
  if diff <(keep "local/point-reach/$run/metrics.csv") <(keep "slurm/point-reach/$run/metrics.csv") >/dev/null \
     && [ "$(wc -l < "slurm/point-reach/$run/metrics.csv")" = 3 ]; then
    echo "  $run: 2 epochs on Slurm, the same metrics as the local pool"
  else
    echo "  $run: DIFFERENT from the local pool"; fail=1
  fi
done
[ "$fail" = 0 ] || exit 1
echo "make test-slurm: the array ran on Slurm ($(ls slurm/slurm | wc -l) task logs) and equals the local pool"
