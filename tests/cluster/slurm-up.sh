#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for tests/cluster: installs slurm-wlm and munge when
# missing (Debian), writes a minimal slurm.conf (this host, its cores, no cgroups), starts munged,
# slurmctld and slurmd, and waits until the node is idle. Idempotent: a cluster already up is left
# as it is. Exit 0 when `sinfo` shows the node idle; otherwise a one-line reason and exit 1.
set -euo pipefail
SUDO=$([ "$(id -u)" = 0 ] || echo sudo)
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  $SUDO apt-get update -qq >/dev/null 2>&1 || true
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null 2>&1 \
    || { echo "slurm-up: could not install slurm-wlm and munge with apt-get"; exit 1; }
fi
host=$(hostname -s)
cpus=$(nproc)
conf=/etc/slurm/slurm.conf
if ! grep -q "^NodeName=$host " "$conf" 2>/dev/null; then
  $SUDO mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
  $SUDO tee "$conf" >/dev/null <<CONF
# written by sievepack's tests/cluster/slurm-up.sh: one node, this machine
ClusterName=sievepack-test
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SchedulerType=sched/backfill
KillWait=5
MinJobAge=600
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
fi
if ! pgrep -x munged >/dev/null; then
  $SUDO mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
  [ -s /etc/munge/munge.key ] || { $SUDO dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 2>/dev/null; }
  $SUDO chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
  $SUDO chmod 0400 /etc/munge/munge.key
  $SUDO -u munge munged 2>/dev/null || $SUDO munged --force
fi
pgrep -x slurmctld >/dev/null || $SUDO slurmctld
pgrep -x slurmd >/dev/null || $SUDO slurmd
for _ in $(seq 1 60); do
  state=$(sinfo -h -N -o "%t" 2>/dev/null | head -n 1 || true)
  case "$state" in
    idle|mix|alloc) exit 0 ;;
    down*|drain*) $SUDO scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true ;;
  esac
  sleep 1
done
echo "slurm-up: the node did not come up idle within 60 s (state '${state:-none}'; see /var/log/slurm/)"
exit 1
