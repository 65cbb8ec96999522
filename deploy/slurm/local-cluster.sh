#!/bin/bash
# A real single-node Slurm on this machine, for trying and testing the recipe (see
# docs/cluster.md): Debian's slurm-wlm and munge, one node with this machine's CPUs, one
# partition `debug`, no cgroups (proctrack/linuxproc, task/none), no accounting.
#
#   deploy/slurm/local-cluster.sh start     # install (apt-get) if needed, configure, start, wait
#   deploy/slurm/local-cluster.sh status    # sinfo
#   deploy/slurm/local-cluster.sh stop      # stop the daemons this script started
#
# Needs root on Debian (12: Slurm 22.05). The node gets AVSIM_SLURM_CPUS CPUs (default: all
# the machine has, `nproc`). The script writes /etc/slurm/slurm.conf only if there is none or
# it is one this script wrote (marked by its first line): it never replaces a real cluster's
# configuration. Daemons talk over 127.0.0.1, so the host name need not resolve. Daemons are started directly (no systemd needed); their logs and pid files
# are in /var/log/slurm and /run/slurm, munge's in /var/log/munge and /run/munge.
set -euo pipefail

CONF=/etc/slurm/slurm.conf
MARK="# avsim local-cluster: written by deploy/slurm/local-cluster.sh"
RUN=/run/slurm
LOG=/var/log/slurm

die() {
    echo "local-cluster: $*" >&2
    exit 1
}

need_root() {
    [ "$(id -u)" = 0 ] || die "must run as root (it installs packages and starts daemons)"
}

install_packages() {
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null; then
        return
    fi
    command -v apt-get >/dev/null || die "slurm-wlm and munge are missing and this is not a Debian-like system (no apt-get)"
    echo "local-cluster: installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q
    apt-get install -y -q slurm-wlm munge
}

write_config() {
    if [ -e "$CONF" ] && [ "$(head -n1 "$CONF")" != "$MARK" ]; then
        die "$CONF exists and was not written by this script; not touching a real cluster's configuration"
    fi
    local host cpus mem
    host=$(hostname -s)
    cpus=${AVSIM_SLURM_CPUS:-$(nproc)}
    case "$cpus" in '' | *[!0-9]* | 0) die "AVSIM_SLURM_CPUS must be a whole number >= 1, got '$cpus'" ;; esac
    # RealMemory as slurmd measures it, so that --mem-per-cpu requests can be met.
    mem=$(slurmd -C | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p')
    mem=${mem:-1000}
    mkdir -p /etc/slurm "$RUN" "$LOG" /var/lib/slurm/slurmctld /var/lib/slurm/slurmd
    chown slurm:slurm "$RUN" "$LOG" /var/lib/slurm/slurmctld
    cat >"$CONF" <<EOF
$MARK
ClusterName=avsim-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=slurm
AuthType=auth/munge
CryptoType=crypto/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/lib/slurm/slurmd
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=60
InactiveLimit=0
MinJobAge=300
KillWait=5
Waittime=0
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    # Debian's cgroup.conf is not needed without cgroup plugins; an empty one keeps slurmd quiet.
    [ -e /etc/slurm/cgroup.conf ] || echo "# no cgroups (proctrack/linuxproc, task/none)" >/etc/slurm/cgroup.conf
    echo "local-cluster: $CONF: node $host, $cpus CPUs, ${mem} MB"
}

alive() { # pidfile
    [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null
}

start_munge() {
    if alive /run/munge/munged.pid; then
        return
    fi
    mkdir -p /run/munge
    chown munge:munge /run/munge
    chmod 0755 /run/munge
    if [ ! -s /etc/munge/munge.key ]; then
        if command -v mungekey >/dev/null; then
            runuser -u munge -- mungekey --create --keyfile=/etc/munge/munge.key
        else
            dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
            chown munge:munge /etc/munge/munge.key
        fi
        chmod 0400 /etc/munge/munge.key
    fi
    runuser -u munge -- munged
    for _ in $(seq 50); do
        munge -n </dev/null | unmunge >/dev/null 2>&1 && return
        sleep 0.1
    done
    die "munged did not come up (see /var/log/munge/munged.log)"
}

wait_idle() {
    local host state
    host=$(hostname -s)
    for _ in $(seq 120); do
        state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
        case "$state" in
            idle* | mixed* | allocated*) echo "local-cluster: node $host is $state"; return ;;
            down* | drain*) scontrol update nodename="$host" state=resume 2>/dev/null || true ;;
        esac
        sleep 0.5
    done
    sinfo -N -l || true
    die "node $host did not become idle within 60 s (see $LOG/slurmctld.log, $LOG/slurmd.log)"
}

start() {
    need_root
    install_packages
    write_config
    start_munge
    alive "$RUN/slurmctld.pid" || slurmctld
    alive "$RUN/slurmd.pid" || slurmd
    wait_idle
}

stop_one() { # name pidfile
    if alive "$2"; then
        local pid
        pid=$(cat "$2")
        kill "$pid"
        for _ in $(seq 100); do
            kill -0 "$pid" 2>/dev/null || { echo "local-cluster: stopped $1"; return; }
            sleep 0.1
        done
        echo "local-cluster: $1 (pid $pid) did not stop within 10 s" >&2
    fi
}

stop() {
    need_root
    stop_one slurmd "$RUN/slurmd.pid"
    stop_one slurmctld "$RUN/slurmctld.pid"
    stop_one munged /run/munge/munged.pid
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    status) sinfo -N -l ;;
    *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
