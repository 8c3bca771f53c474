#!/usr/bin/env bash
# Bring up a single-node Slurm cluster on this machine for `make test-cluster`:
# installs Debian's slurm-wlm and munge when missing, writes /etc/slurm/slurm.conf (one
# `debug` partition on this host), starts munged, slurmctld and slurmd, and waits until the
# node accepts jobs. Idempotent: with the same config and the daemons up it changes nothing.
# Needs root on Debian 12 (bookworm). Any failure exits non-zero with the reason.
set -euo pipefail

WAIT_S=${SLURM_UP_WAIT_S:-120}
CONF_DIR=/etc/slurm
CONF=$CONF_DIR/slurm.conf
LOG_DIR=/var/log/slurm
STATE_DIR=/var/lib/slurm
PLUGIN_DIR=/usr/lib/$(uname -m)-linux-gnu/slurm-wlm

say() { echo "slurm-up: $*" >&2; }
fail() {
    say "error: $*"
    for log in "$LOG_DIR/slurmctld.log" "$LOG_DIR/slurmd.log"; do
        if [ -s "$log" ]; then say "last lines of $log:"; tail -n 15 "$log" >&2; fi
    done
    exit 1
}

[ "$(id -u)" = 0 ] || fail "must run as root (it installs packages and starts daemons)"

# --- packages ----------------------------------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
        || ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
    command -v apt-get >/dev/null || fail "slurm-wlm/munge missing and no apt-get (Debian 12 expected)"
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    # no daemon may start from the package scripts: this script starts them with its config
    policy=/usr/sbin/policy-rc.d
    if [ ! -e "$policy" ]; then
        printf '#!/bin/sh\nexit 101\n' > "$policy"; chmod +x "$policy"
        trap 'rm -f /usr/sbin/policy-rc.d' EXIT
    fi
    apt_install() { apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null; }
    apt_install || { apt-get update -q >/dev/null && apt_install; } \
        || fail "apt-get install slurm-wlm munge failed"
fi
[ -d "$PLUGIN_DIR" ] || fail "no Slurm plugin directory $PLUGIN_DIR"
say "$(slurmctld -V)"

# --- munge (authentication between the Slurm daemons and the clients) --------------------
mkdir -p /etc/munge /run/munge /var/log/munge /var/lib/munge
if [ ! -s /etc/munge/munge.key ]; then
    mungekey --create --keyfile=/etc/munge/munge.key || fail "cannot create the munge key"
fi
chown munge:munge /etc/munge/munge.key /run/munge /var/log/munge /var/lib/munge
chmod 400 /etc/munge/munge.key
munge_ok() { munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }
if ! munge_ok; then
    say "starting munged"
    rm -f /run/munge/munged.pid
    runuser -u munge -- /usr/sbin/munged || fail "munged did not start (see /var/log/munge/munged.log)"
    for _ in $(seq 50); do munge_ok && break; sleep 0.2; done
    munge_ok || fail "munge credentials do not round-trip (munge -n | unmunge)"
fi

# --- slurm.conf --------------------------------------------------------------------------
# the node line as slurmd detects this machine (name, CPUs, sockets, cores, memory)
NODE=$(slurmd -C | head -n 1)
case "$NODE" in NodeName=*) ;; *) fail "slurmd -C did not describe this node: $NODE" ;; esac
HOST=${NODE#NodeName=}
HOST=${HOST%% *}
mkdir -p "$CONF_DIR" "$LOG_DIR" "$STATE_DIR/slurmctld" "$STATE_DIR/slurmd"
NEW=$(mktemp)
cat > "$NEW" <<CONF
# Written by hebbrun tests/cluster/slurm-up.sh: a single-node test cluster.
ClusterName=hebbrun
# daemons and clients meet on the loopback address: no DNS needed
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
PluginDir=$PLUGIN_DIR
StateSaveLocation=$STATE_DIR/slurmctld
SlurmdSpoolDir=$STATE_DIR/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOG_DIR/slurmctld.log
SlurmdLogFile=$LOG_DIR/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
# no accounting daemon: submitit warns that sacct is unavailable (harmless)
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
ReturnToService=2
SlurmdTimeout=60
InactiveLimit=0
KillWait=10
MinJobAge=300
$NODE NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF

pid_alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }
restart=0
if ! cmp -s "$NEW" "$CONF"; then
    say "writing $CONF"
    mv "$NEW" "$CONF"
    chmod 644 "$CONF"
    restart=1
else
    rm -f "$NEW"
fi

# --- daemons -----------------------------------------------------------------------------
for daemon in slurmctld slurmd; do
    pidfile=/run/$daemon.pid
    if pid_alive "$pidfile" && [ "$restart" = 1 ]; then
        say "stopping $daemon (new config)"
        pid=$(cat "$pidfile"); kill "$pid"
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    fi
    if ! pid_alive "$pidfile"; then
        say "starting $daemon"
        "$daemon" || fail "$daemon did not start"
    fi
done

# --- wait until the node takes jobs ------------------------------------------------------
deadline=$((SECONDS + WAIT_S))
state=""
while [ $SECONDS -lt $deadline ]; do
    state=$(sinfo -h -n "$HOST" -p debug -o %t 2>/dev/null || true)
    case "$state" in
        idle|mix|alloc|comp) say "node $HOST is $state (partition debug)"; exit 0 ;;
        drain*|down*|drng*)
            scontrol update nodename="$HOST" state=resume 2>/dev/null || true ;;
    esac
    sleep 1
done
reason=$(sinfo -h -R -o '%E' 2>/dev/null || true)
fail "node $HOST not ready after ${WAIT_S}s (state '${state:-no answer from slurmctld}'${reason:+, reason: $reason})"
