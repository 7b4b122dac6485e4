#!/usr/bin/env bash
# A throw-away one-node Slurm cluster, for CI and local testing, with no systemd.
#
#   scripts/slurm/cluster.sh start  [STATE_DIR]   bring it up (reuses one already up)
#   scripts/slurm/cluster.sh stop   [STATE_DIR]   stop it; always exits 0 (use it in a trap)
#   scripts/slurm/cluster.sh status [STATE_DIR]   exit 0 if up, 1 if not
#   scripts/slurm/cluster.sh env    [STATE_DIR]   print `export SLURM_CONF=...` for eval
#
# STATE_DIR defaults to target/slurm-cluster/ in the repository. Everything the
# cluster writes goes there: slurm.conf, cgroup.conf, a private MUNGE key and
# socket, the controller's state, the slurmd spool, logs and pid files. Nothing
# in /etc is read or written: every Slurm command finds the configuration
# through SLURM_CONF=STATE_DIR/slurm.conf (set it, or eval the `env` output),
# and slurm.conf points Slurm at the private munged socket (AuthInfo=socket=).
# Only when munged refuses STATE_DIR's parents (not searchable by all, or
# writable by others) do its key and socket go to /run/slurm-cluster-munge-*,
# removed again by `stop`.
#
# Needs root and the Debian packages slurmctld, slurmd, slurm-client, munge
# (scripts/slurm/install.sh). Exit codes: 0 ok, 1 failure, 2 usage, 3 the
# packages or root are missing (a caller may SKIP).
#
# Environment (all optional):
#   SLURM_CLUSTER_TIMEOUT      seconds to wait for each daemon (default 60)
#   SLURM_CLUSTER_NAME         ClusterName (default airship)
#   SLURM_CLUSTER_CTLD_PORT    slurmctld port (default 6817)
#   SLURM_CLUSTER_SLURMD_PORT  slurmd port (default 6818)
#   SLURM_CLUSTER_CPUS         CPUs of the node (default: nproc)
#   SLURM_CLUSTER_MEMORY_MB    RealMemory of the node (default: 90% of MemTotal)
set -euo pipefail

usage() {
    sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

[[ $# -ge 1 && $# -le 2 ]] || usage
cmd=$1

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
state=${2:-$repo_root/target/slurm-cluster}
if [[ $cmd == start ]]; then
    mkdir -p "$state" || exit 1
fi
if ! state=$(cd "$state" 2>/dev/null && pwd); then
    # Nothing was ever started there: stop and status have nothing to do.
    [[ $cmd == stop ]] && exit 0
    echo "slurm/cluster: no state dir $state" >&2
    exit 1
fi

timeout_s=${SLURM_CLUSTER_TIMEOUT:-60}
conf=$state/slurm.conf
piddir=$state/pids
logdir=$state/log
export SLURM_CONF=$conf

log() { printf 'slurm/cluster: %s\n' "$*" >&2; }

# --- processes ---------------------------------------------------------------

# alive PID NAME: the process exists, is not a zombie, and its command is NAME.
alive() {
    local pid=$1 name=$2 stat comm
    [[ $pid =~ ^[0-9]+$ ]] || return 1
    stat=$(cat "/proc/$pid/stat" 2>/dev/null) || return 1
    # /proc/PID/stat is "pid (comm) state ..."; comm may hold spaces.
    comm=${stat#*(}
    comm=${comm%)*}
    [[ $comm == "$name" ]] || return 1
    stat=${stat##*) }
    [[ ${stat%% *} != Z ]]
}

pid_of() { cat "$piddir/$1.pid" 2>/dev/null || true; }

# daemon_alive NAME: the daemon recorded by `start` is running.
daemon_alive() { alive "$(pid_of "$1")" "$1"; }

# stop_pid PID NAME: TERM, then KILL after 15 s; never fails.
stop_pid() {
    local pid=$1 name=$2 i
    alive "$pid" "$name" || return 0
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < 150; i++)); do
        alive "$pid" "$name" || return 0
        sleep 0.1
    done
    log "$name ($pid) ignored SIGTERM for 15 s: SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
    for ((i = 0; i < 50; i++)); do
        alive "$pid" "$name" || return 0
        sleep 0.1
    done
    log "$name ($pid) is still there after SIGKILL"
}

# Processes of this cluster that no pid file names: slurmstepd and the jobs it
# runs, recognised by SLURM_CONF=<our slurm.conf> in their environment (and,
# for jobs, SLURM_JOB_ID), never this script or its ancestors.
our_stray_pids() {
    local d pid p mine=" "
    p=$BASHPID
    while [[ $p =~ ^[0-9]+$ && $p != 0 ]]; do
        mine+="$p "
        p=$(awk '/^PPid:/ { print $2 }' "/proc/$p/status" 2>/dev/null || true)
    done
    for d in /proc/[0-9]*; do
        pid=${d#/proc/}
        [[ $mine == *" $pid "* ]] && continue
        grep -qzxF "SLURM_CONF=$conf" "$d/environ" 2>/dev/null || continue
        if alive "$pid" slurmstepd || grep -qz '^SLURM_JOB_ID=' "$d/environ" 2>/dev/null; then
            echo "$pid"
        fi
    done
}

# wait_for SECONDS DAEMON DESCRIPTION CMD...: poll CMD every 0.2 s until it
# succeeds; give up at once if DAEMON (recorded by start) has exited.
wait_for() {
    local secs=$1 daemon=$2 what=$3 deadline
    shift 3
    deadline=$((SECONDS + secs))
    until "$@" >/dev/null 2>&1; do
        if ! daemon_alive "$daemon"; then
            sleep 0.2 # let it finish its log
            log "$daemon exited while waiting for $what"
            return 1
        fi
        if ((SECONDS >= deadline)); then
            log "timed out after ${secs} s waiting for $what"
            return 1
        fi
        sleep 0.2
    done
}

show_logs() {
    local f
    for f in "$logdir"/*.log "$logdir"/*.out; do
        [[ -s $f ]] || continue
        # slurmctld -D and slurmd -D copy their log file to stdout.
        [[ $f == *.out && -s ${f%.out}.log ]] && continue
        printf '\n----- tail of %s -----\n' "$f" >&2
        tail -n 25 "$f" >&2
    done
    printf '\n' >&2
}

# --- health checks -----------------------------------------------------------

munge_dir() { cat "$state/munge.dir" 2>/dev/null || echo "$state/munge"; }

munge_ok() {
    local sock
    sock=$(munge_dir)/munge.socket
    [[ -S $sock ]] && munge -S "$sock" -n </dev/null | unmunge -S "$sock" >/dev/null
}

ctld_ok() { [[ $(timeout 10 scontrol ping 2>/dev/null) == *"is UP"* ]]; }

node_state() {
    local out
    out=$(timeout 10 sinfo -h -N -n "$node" -o '%T' 2>/dev/null) || true
    echo "${out%%$'\n'*}"
}

node_idle() { [[ $(node_state) == idle ]]; }

node=$(hostname -s)

# --- munge directory ---------------------------------------------------------

# munged insists that the directories above its socket are searchable by all
# and that those above its key are writable only by root (or sticky). Use
# STATE_DIR/munge when its ancestors allow it, else a directory under /run.
ancestors_fit_munge() {
    local d=$1 mode owner
    while [[ $d != / ]]; do
        d=$(dirname "$d")
        read -r mode owner < <(stat -c '%a %u' "$d") || return 1
        ((8#$mode & 8#001)) || return 1                       # o+x
        if ((8#$mode & 8#022)) && ! ((8#$mode & 8#1000)); then # g/o+w, not sticky
            return 1
        fi
        [[ $owner == 0 ]] || return 1
    done
}

choose_munge_dir() {
    local dir=$state/munge
    if ! ancestors_fit_munge "$dir"; then
        dir=/run/slurm-cluster-munge-$(printf '%s' "$state" | cksum | cut -d' ' -f1)
        log "munged cannot use $state/munge (permissions of its parents): using $dir"
    fi
    echo "$dir" >"$state/munge.dir"
}

# --- configuration -----------------------------------------------------------

write_conf() {
    local cpus mem mem_total defmem mdir hw topo=""
    cpus=${SLURM_CLUSTER_CPUS:-$(nproc)}
    # The sockets/cores/threads layout slurmd sees, when it has the same CPUs.
    hw=$(/usr/sbin/slurmd -C 2>/dev/null | head -n 1) || true
    if [[ $hw == *" CPUs=$cpus "* ]]; then
        topo=" ${hw#* CPUs="$cpus" }"
        topo=${topo%% RealMemory=*}
    fi
    mem_total=$(awk '/^MemTotal:/ { print int($2 / 1024) }' /proc/meminfo)
    mem=${SLURM_CLUSTER_MEMORY_MB:-$((mem_total * 9 / 10))}
    defmem=$((mem / cpus))
    ((defmem > 1024)) && defmem=1024
    mdir=$(munge_dir)
    cat >"$conf" <<EOF
# Written by scripts/slurm/cluster.sh: a one-node cluster for tests. Do not edit.
ClusterName=${SLURM_CLUSTER_NAME:-airship}
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=${SLURM_CLUSTER_CTLD_PORT:-6817}
SlurmdPort=${SLURM_CLUSTER_SLURMD_PORT:-6818}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$mdir/munge.socket
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/run/slurmctld.pid
SlurmdPidFile=$state/run/slurmd.pid
SlurmctldLogFile=$logdir/slurmctld.log
SlurmdLogFile=$logdir/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig=$state/plugstack.conf
# No cgroups here ("cgroup namespace 'freezer' not mounted" drains the node).
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobContainerType=job_container/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/builtin
# Schedule at once on every event (the defaults leave seconds between passes).
SchedulerParameters=batch_sched_delay=0,sched_interval=1
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
DefMemPerCPU=$defmem
# sbatch --wait polls every 2 s while MinJobAge <= 2 (and backs off to 32 s
# otherwise); 22.05 raises 0 to 2 anyway. Finished jobs leave after ~2 s, so
# submit a dependent job before waiting on what it depends on.
MinJobAge=2
MailProg=/bin/true
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
ReturnToService=2
SlurmdParameters=config_overrides
InactiveLimit=0
KillWait=5
Waittime=0
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus${topo} RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
    # Read only if a cgroup plugin is configured; harmless otherwise.
    cat >"$state/cgroup.conf" <<'EOF'
# Written by scripts/slurm/cluster.sh. No cgroup plugin is configured.
CgroupPlugin=autodetect
IgnoreSystemd=yes
ConstrainCores=no
ConstrainRAMSpace=no
ConstrainDevices=no
EOF
    : >"$state/plugstack.conf"
}

# --- commands ----------------------------------------------------------------

need_tools() {
    local t
    for t in munged munge unmunge mungekey slurmctld slurmd scontrol sinfo sbatch setpriv; do
        if ! command -v "$t" >/dev/null 2>&1 && [[ ! -x /usr/sbin/$t ]]; then
            log "SKIP: $t not found: run scripts/slurm/install.sh"
            exit 3
        fi
    done
    if [[ $(id -u) -ne 0 ]]; then
        log "SKIP: the cluster's daemons must be started as root"
        exit 3
    fi
}

all_up() {
    daemon_alive munged && daemon_alive slurmctld && daemon_alive slurmd &&
        munge_ok && ctld_ok && node_idle
}

# Refuse to start beside Slurm daemons that are not ours (same ports).
check_foreign() {
    local name d pid
    for d in /proc/[0-9]*; do
        pid=${d#/proc/}
        for name in slurmctld slurmd; do
            if alive "$pid" "$name" && [[ $pid != "$(pid_of "$name")" ]]; then
                log "another $name (pid $pid) is running on this machine; not starting beside it"
                exit 1
            fi
        done
    done
}

start_daemon() { # NAME CMD...: start CMD in the background, record its pid
    local name=$1
    shift
    "$@" </dev/null >"$logdir/$name.out" 2>&1 &
    echo $! >"$piddir/$name.pid"
}

fail_start() {
    log "start failed: $*"
    show_logs
    do_stop
    exit 1
}

do_start() {
    need_tools
    export PATH=$PATH:/usr/sbin:/sbin
    if all_up; then
        log "already running (reused): export SLURM_CONF=$conf"
        return 0
    fi
    if daemon_alive munged || daemon_alive slurmctld || daemon_alive slurmd; then
        log "partly running: stopping it first"
        do_stop
    fi
    check_foreign

    local t0=$SECONDS mdir
    rm -rf "$state/ctld" "$state/spool" "$state/run" "$logdir" "$piddir"
    mkdir -p "$state/ctld" "$state/spool" "$state/run" "$logdir" "$piddir"
    choose_munge_dir
    mdir=$(munge_dir)
    mkdir -p "$mdir"
    chown munge:munge "$mdir"
    chmod 0755 "$mdir"
    rm -f "$mdir/munge.socket" "$mdir/munge.socket.lock" "$mdir/munged.pid"
    if [[ ! -s $mdir/munge.key ]]; then
        rm -f "$mdir/munge.key"
        setpriv --reuid=munge --regid=munge --init-groups \
            mungekey --create --keyfile="$mdir/munge.key" >/dev/null 2>&1 ||
            dd if=/dev/urandom of="$mdir/munge.key" bs=1024 count=1 status=none
    fi
    chown munge:munge "$mdir/munge.key"
    chmod 0400 "$mdir/munge.key"
    write_conf

    start_daemon munged setpriv --reuid=munge --regid=munge --init-groups \
        /usr/sbin/munged -F --key-file="$mdir/munge.key" --socket="$mdir/munge.socket" \
        --pid-file="$mdir/munged.pid" --seed-file="$mdir/munged.seed" \
        --log-file="$logdir/munged.log"
    wait_for "$timeout_s" munged munged munge_ok || fail_start "munged did not come up"

    start_daemon slurmctld /usr/sbin/slurmctld -D -c -i -f "$conf"
    wait_for "$timeout_s" slurmctld "slurmctld (scontrol ping)" ctld_ok ||
        fail_start "slurmctld did not come up"

    start_daemon slurmd /usr/sbin/slurmd -D -f "$conf"
    if ! wait_for "$timeout_s" slurmd "node $node idle" node_idle; then
        fail_start "node $node is '$(node_state)', not idle"
    fi
    if ! { daemon_alive munged && daemon_alive slurmctld && daemon_alive slurmd; }; then
        fail_start "a daemon exited"
    fi
    log "up in $((SECONDS - t0)) s: node $node, partition debug; export SLURM_CONF=$conf"
}

do_stop() {
    export PATH=$PATH:/usr/sbin:/sbin
    local pid name i
    # Cancel what is left, while the controller can still be asked.
    if daemon_alive slurmctld && command -v scancel >/dev/null 2>&1; then
        timeout 10 scancel --quiet --full --partition=debug >/dev/null 2>&1 || true
    fi
    stop_pid "$(pid_of slurmd)" slurmd
    stop_pid "$(pid_of slurmctld)" slurmctld
    # slurmstepd and job processes outlive slurmd: end those of this cluster.
    for i in 1 2; do
        for pid in $(our_stray_pids); do
            kill -"$([[ $i == 1 ]] && echo TERM || echo KILL)" "$pid" 2>/dev/null || true
        done
        [[ -z $(our_stray_pids) ]] && break
        sleep 1
    done
    stop_pid "$(pid_of munged)" munged
    for name in slurmd slurmctld munged; do
        rm -f "$piddir/$name.pid"
    done
    # A /run fallback for munge is ours alone: remove it (key included).
    local mdir
    mdir=$(munge_dir)
    if [[ $mdir == /run/slurm-cluster-munge-* ]]; then
        rm -rf "$mdir" "$state/munge.dir"
    else
        rm -f "$mdir/munge.socket" "$mdir/munge.socket.lock" 2>/dev/null || true
    fi
    log "stopped"
    return 0
}

do_status() {
    local name pid rc=0
    export PATH=$PATH:/usr/sbin:/sbin
    echo "state dir: $state"
    echo "SLURM_CONF=$conf"
    for name in munged slurmctld slurmd; do
        pid=$(pid_of "$name")
        if alive "$pid" "$name"; then
            echo "$name: running (pid $pid)"
        else
            echo "$name: not running"
            rc=1
        fi
    done
    if ((rc == 0)); then
        timeout 10 scontrol ping 2>&1 || rc=1
        timeout 10 sinfo 2>&1 || rc=1
        case $(node_state) in
        idle | mixed | allocated | completing) ;;
        *) rc=1 ;;
        esac
    fi
    return "$rc"
}

case $cmd in
start) do_start ;;
stop) do_stop || true ;;
status) do_status ;;
env) printf 'export SLURM_CONF=%q\n' "$conf" ;;
*) usage ;;
esac
