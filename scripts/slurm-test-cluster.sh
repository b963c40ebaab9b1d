#!/usr/bin/env bash
# A throw-away one-node Slurm cluster on this machine, for the integration tests of
# `repose sweep|calibrate --scheduler slurm` (crates/repose/tests/slurm.rs).
#
#   scripts/slurm-test-cluster.sh start   # install if missing, configure, start, wait for idle
#   scripts/slurm-test-cluster.sh stop    # cancel what is left, stop the daemons by their pids
#   scripts/slurm-test-cluster.sh status  # sinfo of the running cluster
#
# Needs root (it installs Debian's slurmctld, slurmd, slurm-client and munge with apt-get when
# they are missing, and runs munged as the munge user). No systemd: the daemons are started
# directly and stopped by the pids they recorded. Everything lives in $REPOSE_SLURM_DIR
# (default /tmp/repose-slurm): slurm.conf, state, spool, logs, pid files. Client commands find
# the configuration through /etc/slurm/slurm.conf, which this script links to its own when no
# file is there (and removes again on stop), or through SLURM_CONF=$REPOSE_SLURM_DIR/slurm.conf.
set -euo pipefail

BASE="${REPOSE_SLURM_DIR:-/tmp/repose-slurm}"
CONF="$BASE/slurm.conf"
PORT_CTLD=6817
PORT_SLURMD=6818
export SLURM_CONF="$CONF"

say() { echo "slurm-test-cluster: $*" >&2; }
die() { say "error: $*"; exit 1; }

alive() { [ -n "${1:-}" ] && kill -0 "$1" 2>/dev/null; }
pid_of() { [ -s "$1" ] && cat "$1" || true; }

port_in_use() {
  # /proc/net/tcp lists listening sockets (state 0A) with the port in hex.
  local hex
  hex=$(printf '%04X' "$1")
  grep -qE "^ *[0-9]+: [0-9A-F]+:$hex [0-9A-F]+:0000 0A" /proc/net/tcp /proc/net/tcp6 2>/dev/null
}

install_packages() {
  local missing=()
  command -v slurmctld >/dev/null 2>&1 || missing+=(slurmctld)
  command -v slurmd >/dev/null 2>&1 || missing+=(slurmd)
  command -v sbatch >/dev/null 2>&1 || missing+=(slurm-client)
  command -v munged >/dev/null 2>&1 || missing+=(munge)
  if [ ${#missing[@]} -gt 0 ]; then
    [ "$(id -u)" = 0 ] || die "Slurm is not installed (${missing[*]} missing) and only root can install it"
    command -v apt-get >/dev/null 2>&1 || die "Slurm is not installed and there is no apt-get to install it"
    say "installing ${missing[*]} (apt-get)"
    apt-get update -qq >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      slurmctld slurmd slurm-client munge >/dev/null
  fi
}

write_conf() {
  local node hw
  node=$(hostname -s)
  # The hardware line as slurmd finds it: a node that declares more is drained.
  hw=$(slurmd -C | head -n 1 | sed -e 's/^NodeName=[^ ]* //')
  mkdir -p "$BASE/state" "$BASE/spool" "$BASE/run" "$BASE/log" "$BASE/munge"
  cat >"$CONF" <<EOF
# Written by scripts/slurm-test-cluster.sh for a one-node test cluster.
ClusterName=repose-ci
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
SlurmctldPort=$PORT_CTLD
SlurmdPort=$PORT_SLURMD
StateSaveLocation=$BASE/state
SlurmdSpoolDir=$BASE/spool
SlurmctldPidFile=$BASE/run/slurmctld.pid
SlurmdPidFile=$BASE/run/slurmd.pid
SlurmctldLogFile=$BASE/log/slurmctld.log
SlurmdLogFile=$BASE/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$BASE/log/jobcomp.txt
MpiDefault=none
MailProg=/bin/true
SchedulerType=sched/backfill
DependencyParameters=kill_invalid_depend
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MinJobAge=600
KillWait=5
NodeName=$node NodeAddr=127.0.0.1 $hw State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
}

start() {
  install_packages
  if alive "$(pid_of "$BASE/run/slurmctld.pid")" || alive "$(pid_of "$BASE/run/slurmd.pid")"; then
    die "a cluster from $BASE is already running (stop it first: $0 stop)"
  fi
  if port_in_use $PORT_CTLD || port_in_use $PORT_SLURMD; then
    die "port $PORT_CTLD or $PORT_SLURMD is in use: another Slurm runs on this machine"
  fi
  rm -rf "$BASE/state" "$BASE/spool"
  write_conf
  if [ ! -e /etc/slurm/slurm.conf ] && [ -d /etc/slurm ] && [ -w /etc/slurm ]; then
    ln -s "$CONF" /etc/slurm/slurm.conf
    echo /etc/slurm/slurm.conf >"$BASE/run/linked-conf"
  fi

  # munge: as the munge user, its pid file in a folder that user owns.
  chown munge:munge "$BASE/munge"
  chown munge:munge /etc/munge/munge.key && chmod 0400 /etc/munge/munge.key
  # Its socket is at the default path, where Slurm's munge plugin looks.
  mkdir -p /run/munge && chown munge:munge /run/munge
  if ! alive "$(pid_of "$BASE/munge/munged.pid")"; then
    runuser -u munge -- munged --pid-file="$BASE/munge/munged.pid" \
      --log-file="$BASE/munge/munged.log" --seed-file="$BASE/munge/munged.seed" \
      --origin=127.0.0.1 \
      || die "munged did not start: see $BASE/munge/munged.log"
  fi

  slurmctld -f "$CONF" || die "slurmctld did not start: see $BASE/log/slurmctld.log"
  slurmd -f "$CONF" -N "$(hostname -s)" || die "slurmd did not start: see $BASE/log/slurmd.log"

  local state="" t=0
  while [ $t -lt 300 ]; do
    state=$(sinfo -h -o %T 2>/dev/null | head -n 1 || true)
    [ "$state" = idle ] && break
    sleep 0.2
    t=$((t + 1))
  done
  [ "$state" = idle ] || die "the node is '$state', not idle, after 60 s: see $BASE/log/"
  say "up: node $(hostname -s) idle ($(sinfo -h -o '%c CPUs, %m MB'), SLURM_CONF=$CONF)"
}

stop() {
  if alive "$(pid_of "$BASE/run/slurmctld.pid")"; then
    scancel --user="$(id -un)" 2>/dev/null || true
    scontrol shutdown >/dev/null 2>&1 || true
  fi
  local pid t
  for f in "$BASE/run/slurmctld.pid" "$BASE/run/slurmd.pid"; do
    pid=$(pid_of "$f")
    t=0
    while alive "$pid" && [ $t -lt 100 ]; do sleep 0.1; t=$((t + 1)); done
    if alive "$pid"; then
      say "$(basename "$f" .pid) (pid $pid) did not stop after 10 s: killing it"
      kill "$pid" 2>/dev/null || true
    fi
  done
  pid=$(pid_of "$BASE/munge/munged.pid")
  if alive "$pid"; then
    kill "$pid" 2>/dev/null || true
  fi
  if [ -s "$BASE/run/linked-conf" ]; then
    rm -f "$(cat "$BASE/run/linked-conf")" "$BASE/run/linked-conf"
  fi
  say "stopped"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) sinfo ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
