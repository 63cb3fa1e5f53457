#!/bin/sh
# Copied from ../shared/tools/slurm-single-node.sh of these machines (the project's CI
# machines have no ../shared). A single-node Slurm for scripts/slurm/test.sh.
# A single-node Slurm cluster on these machines (Debian bookworm packages, root, no systemd, no cgroups).
# Usage: sh slurm-single-node.sh        # install, start munge + slurmctld + slurmd, run a 4-task array smoke test
#        sh slurm-single-node.sh stop   # stop the daemons by their pidfiles and remove their state
set -eu
if [ "${1:-}" = stop ]; then
  for f in /run/slurmd.pid /run/slurmctld.pid /run/munge/munged.pid; do
    p=$(cat $f 2>/dev/null) && kill $p 2>/dev/null || continue
    n=0; while kill -0 $p 2>/dev/null && [ $n -lt 100 ]; do n=$((n+1)); sleep 0.1; done
    kill -9 $p 2>/dev/null || true; done
  rm -rf /var/spool/slurmctld /var/spool/slurmd /var/log/slurm; exit 0
fi
install_slurm() {
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
    slurmctld slurmd slurm-client munge >/dev/null
}
# (a machine whose package lists are empty or stale needs them read first)
install_slurm || { apt-get update -q >/dev/null && install_slurm; }
# munge: postinst normally creates the key; start munged directly (no systemd)
[ -s /etc/munge/munge.key ] || runuser -u munge -- mungekey -c
install -d -o munge -g munge -m 755 /run/munge
runuser -u munge -- /usr/sbin/munged
munge -n | unmunge >/dev/null
H=$(hostname -s)
getent hosts "$H" >/dev/null || echo "127.0.0.1 $H" >>/etc/hosts
MEM=$(free -m | awk '/^Mem:/{print int($2*0.9)}')
mkdir -p /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
cat >/etc/slurm/slurm.conf <<EOF
ClusterName=ci
SlurmctldHost=$H
SlurmUser=root
AuthType=auth/munge
MpiDefault=none
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ReturnToService=2
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
NodeName=$H CPUs=$(nproc) RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld; slurmd        # both daemonize and write their pidfiles
i=0; until [ "$(sinfo -h -o %t 2>/dev/null)" = idle ]; do
  i=$((i+1)); [ $i -lt 120 ] || { sinfo; tail /var/log/slurm/*.log; exit 1; }; sleep 0.5; done
sinfo
# smoke test
out=$(mktemp -d)
sbatch --wait --array=0-3 -o "$out/smoke-%A_%a.txt" \
  --wrap 'echo task $SLURM_ARRAY_TASK_ID of $SLURM_ARRAY_TASK_COUNT on $(hostname)'
cat "$out"/smoke-*.txt; rm -rf "$out"
srun -n1 hostname
