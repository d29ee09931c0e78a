#!/usr/bin/env bash
# A real one-machine Slurm cluster in a scratch folder, for the tests (docs/batch.md's job array
# runs on it: tests/py/test_batch_slurm.py) and for trying a job script by hand:
#
#   tools/slurm_cluster.sh [--cpus N] [--keep] DIR -- CMD [ARGS...]
#
# makes DIR (absent or empty), starts munged (its own key and socket in DIR), slurmctld and slurmd
# (on 127.0.0.1, free ports) with one node and one partition `batch` of N CPUs (default 2), waits
# until the node is idle, runs CMD with SLURM_CONF pointing at the cluster (so sbatch, squeue,
# scancel, scontrol talk to it), then cancels every job, stops every process it started (daemons,
# slurmstepd, the jobs' processes) and removes DIR (--keep leaves DIR for reading its logs in
# DIR/log). Exits with CMD's status; 3 when the cluster could not start, with the reason and the
# daemons' log tails on stderr. Everything happens under an EXIT/INT/TERM trap, so nothing is left
# running whatever way it ends.
#
# The node also offers 2 "gpu" generic resources that are only counters (no device file behind
# them): docs/batch.md's `#SBATCH --gpus=1` is then accepted as written, and the jobs run on the
# CPU. Needs Debian's slurm-wlm and munge (tools/packages.txt). Runs as any user that may start
# processes; root is not needed (the jobs run as the user who runs this).
set -euo pipefail
me="slurm_cluster.sh"
die() { echo "$me: error: $*" >&2; exit 3; }

cpus=2
keep=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --cpus) cpus="$2"; shift 2 ;;
    --keep) keep=1; shift ;;
    --) die "no scratch folder before --" ;;
    -*) die "unknown option $1" ;;
    *) break ;;
  esac
done
[[ $# -ge 3 && "$2" == "--" ]] || die "usage: $me [--cpus N] [--keep] DIR -- CMD [ARGS...]"
[[ "$cpus" =~ ^[1-9][0-9]*$ ]] || die "--cpus $cpus: expected a positive whole number"
dir="$1"
shift 2
for b in munged slurmctld slurmd sbatch sinfo scancel squeue; do
  command -v "$b" >/dev/null || die "$b not found (Debian packages slurm-wlm and munge, tools/packages.txt)"
done
if [[ -e "$dir" ]]; then
  [[ -d "$dir" && -z "$(ls -A "$dir")" ]] || die "$dir exists and is not an empty folder"
fi
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
user="$(id -un)"
host="$(hostname -s)"

# Every process this cluster starts carries this variable (the daemons pass it on to slurmstepd
# and the jobs inherit the submitter's environment), which is how the clean-up finds exactly
# them and nothing else on the machine.
export HAPTIC_SLURM_CLUSTER="$dir"
export SLURM_CONF="$dir/etc/slurm.conf"
mkdir -p "$dir/etc" "$dir/munge" "$dir/log" "$dir/state" "$dir/spool"
chmod 700 "$dir/munge"

ours() {  # PIDs of the processes carrying HAPTIC_SLURM_CLUSTER=$dir, this script and CMD's shell excepted
  local p
  for p in /proc/[0-9]*; do
    p="${p#/proc/}"
    [[ "$p" == "$$" || "$p" == "$BASHPID" ]] && continue
    { tr '\0' '\n' < "/proc/$p/environ"; } 2>/dev/null | grep -qxF "HAPTIC_SLURM_CLUSTER=$dir" && echo "$p"
  done
  return 0
}

log_tails() {
  local f
  for f in "$dir"/log/*.log; do
    [[ -s "$f" ]] || continue
    echo "--- $f (last lines)" >&2
    tail -n 15 "$f" >&2
  done
}

munged_pid="" ctld_pid="" slurmd_pid=""
stopped=0
stop_all() {
  local rc=$?
  ((stopped)) && return
  stopped=1
  set +e
  if [[ -n "$ctld_pid" ]]; then
    scancel --quiet --user="$user" >/dev/null 2>&1
    for _ in $(seq 50); do [[ -z "$(squeue -h -o %i 2>/dev/null)" ]] && break; sleep 0.1; done
  fi
  local p
  for p in $slurmd_pid $ctld_pid; do kill -TERM "$p" 2>/dev/null; done
  for _ in $(seq 50); do
    kill -0 $slurmd_pid $ctld_pid 2>/dev/null || break
    sleep 0.1
  done
  [[ -n "$munged_pid" ]] && kill -TERM "$munged_pid" 2>/dev/null
  for _ in $(seq 50); do kill -0 "$munged_pid" 2>/dev/null || break; sleep 0.1; done
  # What is left (a slurmstepd, a job's process, a daemon that did not stop): killed outright.
  for _ in 1 2 3; do
    local left
    left="$(ours)"
    [[ -z "$left" ]] && break
    kill -KILL $left 2>/dev/null
    sleep 0.2
  done
  wait 2>/dev/null
  if [[ -n "$(ours)" ]]; then
    echo "$me: warning: processes left: $(ours)" >&2
  fi
  if ((keep)); then
    echo "$me: kept $dir (logs in $dir/log)" >&2
  else
    rm -rf "$dir"
  fi
  exit "$rc"
}
trap stop_all EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# munge: a key of its own, socket, pid, seed and log in DIR. --force: munged refuses a socket
# folder it did not make for a system install (and root) otherwise; the folder is ours and 0700.
dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$dir/munge/munge.key"
socket="$dir/munge/munge.socket.2"
munged --force --foreground --socket="$socket" --key-file="$dir/munge/munge.key" \
  --pid-file="$dir/munge/munged.pid" --seed-file="$dir/munge/munged.seed" \
  --log-file="$dir/log/munged.log" >"$dir/log/munged.out" 2>&1 &
munged_pid=$!
disown "$munged_pid"  # its end is checked with kill -0, not reported by the shell
for _ in $(seq 100); do [[ -S "$socket" ]] && break; kill -0 "$munged_pid" 2>/dev/null || break; sleep 0.05; done
[[ -S "$socket" ]] || { cat "$dir/log/munged.out" >&2; log_tails; die "munged did not start"; }

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
ctld_port="$(free_port)"
slurmd_port="$(free_port)"
while [[ "$slurmd_port" == "$ctld_port" ]]; do slurmd_port="$(free_port)"; done

# No cgroups (a container or chroot seldom gives them): processes tracked through /proc,
# no task binding, no accounting. CR_CPU: the node's CPUs are what jobs are scheduled by.
cat > "$SLURM_CONF" <<EOF
ClusterName=haptic
SlurmctldHost=${host}(127.0.0.1)
SlurmctldPort=${ctld_port}
SlurmdPort=${slurmd_port}
SlurmUser=${user}
SlurmdUser=${user}
AuthType=auth/munge
AuthInfo=socket=${socket}
CredType=cred/munge
StateSaveLocation=${dir}/state
SlurmdSpoolDir=${dir}/spool
SlurmctldPidFile=${dir}/slurmctld.pid
SlurmdPidFile=${dir}/slurmd.pid
SlurmctldLogFile=${dir}/log/slurmctld.log
SlurmdLogFile=${dir}/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=${HAPTIC_SLURMD_DEBUG:-info}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
GresTypes=gpu
ReturnToService=2
SlurmdParameters=config_overrides
PlugStackConfig=${dir}/etc/plugstack.conf
SlurmdTimeout=30
SlurmctldTimeout=30
InactiveLimit=0
KillWait=2
MinJobAge=300
NodeName=n1 NodeHostname=${host} NodeAddr=127.0.0.1 CPUs=${cpus} Gres=gpu:2 RealMemory=1000 State=UNKNOWN
PartitionName=batch Nodes=n1 Default=YES MaxTime=INFINITE State=UP
EOF
# Slurm drops a GPU without a device file; two empty files stand in for /dev/nvidia0..1 (with
# task/none nothing opens or binds them).
mkdir -p "$dir/dev"
: > "$dir/dev/gpu0"
: > "$dir/dev/gpu1"
echo "NodeName=n1 Name=gpu File=$dir/dev/gpu[0-1]" > "$dir/etc/gres.conf"
: > "$dir/etc/plugstack.conf"

slurmctld -D -i -f "$SLURM_CONF" >"$dir/log/slurmctld.out" 2>&1 &
ctld_pid=$!
disown "$ctld_pid"
slurmd -D -N n1 -f "$SLURM_CONF" >"$dir/log/slurmd.out" 2>&1 &
slurmd_pid=$!
disown "$slurmd_pid"

state=""
for _ in $(seq 300); do
  kill -0 "$ctld_pid" 2>/dev/null || { cat "$dir/log/slurmctld.out" >&2; log_tails; die "slurmctld exited"; }
  kill -0 "$slurmd_pid" 2>/dev/null || { cat "$dir/log/slurmd.out" >&2; log_tails; die "slurmd exited"; }
  state="$(sinfo -h -N -o %T 2>/dev/null || true)"
  [[ "$state" == "idle" ]] && break
  sleep 0.1
done
[[ "$state" == "idle" ]] || { log_tails; die "the node is not idle after 30 s (state: ${state:-none})"; }

set +e
"$@"
rc=$?
set -e
exit "$rc"
