#!/usr/bin/env bash
# A single-node SLURM cluster on this host for the SLURM tests (tests/test_slurm.py).
# Idempotent; needs root; no systemd: munged, slurmctld and slurmd run as plain daemons.
# No accounting database (jobs are followed with squeue) and no cgroups (linuxproc/none).
set -euo pipefail

if [ "$(id -u)" -ne 0 ]; then
    echo "slurm_up.sh: needs root (apt-get, /etc/slurm, daemons)" >&2
    exit 1
fi

log() { echo "== slurm_up: $*"; }

# --- packages (Debian bookworm: slurm 22.05) -------------------------------------------
missing=()
for cmd in munged slurmctld slurmd sbatch; do
    command -v "$cmd" >/dev/null 2>&1 || missing+=("$cmd")
done
if [ "${#missing[@]}" -gt 0 ]; then
    log "installing slurmctld slurmd slurm-client munge (missing: ${missing[*]})"
    export DEBIAN_FRONTEND=noninteractive
    # Keep the packages' maintainer scripts from starting services: this script starts them.
    policy=/usr/sbin/policy-rc.d
    had_policy=0
    [ -e "$policy" ] && had_policy=1
    if [ "$had_policy" -eq 0 ]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy"
        chmod +x "$policy"
    fi
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null
    if [ "$had_policy" -eq 0 ]; then
        rm -f "$policy"
    fi
fi

# --- slurm.conf for this host ----------------------------------------------------------
node=$(hostname -s)
cpus=$(nproc)
mem_total_mb=$(awk '/^MemTotal:/ {print int($2 / 1024)}' /proc/meminfo)
# Leave room for the OS and the snakemake driver; slurmd drains a node that has less
# memory than slurm.conf claims, so err low.
margin_mb=$((mem_total_mb / 10 > 1024 ? mem_total_mb / 10 : 1024))
real_mem_mb=$((mem_total_mb - margin_mb))

conf_dir=/etc/slurm
conf=$conf_dir/slurm.conf
mkdir -p "$conf_dir" /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/slurm
chown slurm:slurm /var/spool/slurmctld /var/log/slurm /run/slurm

new_conf=$(mktemp)
cat >"$new_conf" <<EOF
# Written by .ci/slurm_up.sh: a single-node cluster on ${node}.
ClusterName=realscale
SlurmctldHost=${node}(127.0.0.1)
SlurmUser=slurm
SlurmdUser=root
AuthType=auth/munge
CryptoType=crypto/munge
MpiDefault=none
MailProg=/bin/true
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
# No cgroups: processes are tracked through /proc and tasks are not bound.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
# No accounting database: snakemake follows jobs with squeue (--slurm-status-command
# squeue), so finished jobs must stay visible there long enough (MinJobAge).
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MinJobAge=600
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
SlurmctldTimeout=60
SlurmdTimeout=60
InactiveLimit=0
KillWait=10
Waittime=0
NodeName=${node} NodeAddr=127.0.0.1 CPUs=${cpus} RealMemory=${real_mem_mb} State=UNKNOWN
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
conf_changed=0
if ! cmp -s "$new_conf" "$conf"; then
    install -m 644 "$new_conf" "$conf"
    conf_changed=1
    log "wrote $conf (node $node, $cpus CPUs, RealMemory $real_mem_mb MB)"
fi
rm -f "$new_conf"

# --- munge -------------------------------------------------------------------------------
mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
if [ ! -s /etc/munge/munge.key ]; then
    log "creating /etc/munge/munge.key"
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
fi
chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
chmod 700 /etc/munge /var/lib/munge /var/log/munge
chmod 755 /run/munge
chmod 400 /etc/munge/munge.key

# A daemon runs when the pid in its pid file is alive (no procps needed).
running() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

if ! running /run/munge/munged.pid; then
    log "starting munged"
    runuser -u munge -- /usr/sbin/munged
fi
for _ in $(seq 1 50); do
    munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break
    sleep 0.2
done
munge -n | unmunge >/dev/null || { echo "slurm_up.sh: munge does not answer" >&2; exit 1; }

# --- slurmctld and slurmd ---------------------------------------------------------------
if running /run/slurm/slurmctld.pid && [ "$conf_changed" -eq 1 ]; then
    log "slurm.conf changed: scontrol reconfigure"
    scontrol reconfigure || true
fi
if ! running /run/slurm/slurmctld.pid; then
    log "starting slurmctld"
    /usr/sbin/slurmctld
fi
if ! running /run/slurm/slurmd.pid; then
    log "starting slurmd"
    /usr/sbin/slurmd
fi

# --- wait until the node takes jobs ------------------------------------------------------
state=""
for i in $(seq 1 60); do
    state=$(sinfo --noheader --nodes="$node" --format=%T 2>/dev/null | head -n1 || true)
    case "$state" in
        idle | mixed | allocated | completing)
            log "node $node is $state"
            sinfo
            exit 0
            ;;
        down* | drain* | drained* | fail*)
            # A node left down or drained by an earlier run (or a reboot) is fine to resume.
            if [ "$i" -gt 2 ]; then
                scontrol update NodeName="$node" State=RESUME 2>/dev/null || true
            fi
            ;;
    esac
    sleep 1
done
echo "slurm_up.sh: node $node not idle after 60 s (state: '${state:-no answer}')" >&2
tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
exit 1
