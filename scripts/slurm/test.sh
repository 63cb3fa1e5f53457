#!/bin/bash
# `make test-slurm`: a pellicle sweep on a real single-node Slurm (issue 15).
#
# Starts munge, slurmctld and slurmd (scripts/slurm/single-node.sh; Debian's
# packages, root), submits an 8-point sweep (neb on the default scene at n = 64,
# boundary.delta x moduli.T) as a 4-task array, cancels one task with SIGTERM
# while it runs, resubmits the array (the points done are skipped), merges the
# summary and checks it against a local `--jobs 2` run of the same sweep point
# for point. The daemons are stopped by their pidfiles at the end, also when a
# step fails.
set -euo pipefail
REPO=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${PELLICLE_BIN:-$REPO/target/release/pellicle}
PY=${PYTHON:-python3}
[ -x "$BIN" ] || { echo "test-slurm: no pellicle binary at $BIN" >&2; exit 1; }
WORK=$(mktemp -d)
cleanup() {
    sh "$REPO/scripts/slurm/single-node.sh" stop || true
    rm -rf "$WORK"
}
trap cleanup EXIT
sh "$REPO/scripts/slurm/single-node.sh" > "$WORK/slurm-setup.log" 2>&1 || {
    cat "$WORK/slurm-setup.log" >&2
    exit 1
}
echo "test-slurm: single-node Slurm up ($(sinfo -h -o '%n %t %c CPUs'))"

sed 's/^n = 16/n = 64/' "$REPO/configs/default.toml" > "$WORK/scene.toml"
for name in slurm local; do
    cat > "$WORK/$name.toml" <<EOF
scene = "scene.toml"
job = "neb"
output = "$name"
[axes]
"boundary.delta" = [0.4, 0.5]
"moduli.T" = [1.0, 1.2, 1.4, 1.6]
EOF
done

cd "$WORK"
submit() { # submit the array without waiting; print its job id
    sbatch --parsable --array=0-3 -o "$WORK/task-%A_%a.out" \
        --export=ALL,PELLICLE="$BIN" "$REPO/scripts/slurm/sweep.sbatch" "$WORK/slurm.toml"
}
wait_for() { # wait until job $1 has left the queue
    local i=0
    while [ -n "$(squeue -h -j "$1" 2>/dev/null)" ]; do
        i=$((i + 1)); [ $i -lt 1200 ] || { echo "test-slurm: job $1 did not end" >&2; exit 1; }
        sleep 0.1
    done
}

JOB=$(submit)
# cancel task 1 with SIGTERM once it is running its first point
i=0
# (its points are 1 and 5: index % 4 == 1)
until [ "$(squeue -h -j "${JOB}_1" -o %t 2>/dev/null)" = R ] && ls slurm/p0001-*.log > /dev/null 2>&1; do
    i=$((i + 1)); [ $i -lt 600 ] || { echo "test-slurm: task 1 never ran" >&2; exit 1; }
    sleep 0.05
done
# (scancel's status is non-zero where one of the task's steps had already ended)
scancel --full --signal=TERM "${JOB}_1" || true
wait_for "$JOB"
"$BIN" sweep slurm.toml --status | tee status-after-cancel.txt
# the cancelled task's points (1 and 5) are missing, and only they
grep -Eq "^missing: \[(1, 5|1|5)\]$" status-after-cancel.txt || {
    echo "test-slurm: the SIGTERM did not leave task 1's points missing" >&2
    exit 1
}

# the point stopped mid-band (if the signal came while its band ran) keeps
# its checkpoint
resumable=$(sed -n 's/^resumable from their checkpoints: \[\(.*\)\]$/\1/p' status-after-cancel.txt)

# resubmit: only what is missing runs, a stopped band from its checkpoint
JOB=$(submit)
wait_for "$JOB"
"$BIN" sweep slurm.toml --merge | tee merged.txt
grep -q "8 of 8 points done, 0 missing, 0 failed" merged.txt
for p in ${resumable//,/ }; do
    grep -q "resuming from" slurm/p$(printf %04d "$p")-*.log || {
        echo "test-slurm: point $p had a checkpoint but did not resume from it" >&2
        exit 1
    }
    echo "test-slurm: point $p resumed from its checkpoint"
done

"$BIN" sweep local.toml --jobs 2 > local.txt
"$PY" - <<'EOF'
import h5py, numpy as np
a, b = h5py.File("slurm/summary.h5", "r"), h5py.File("local/summary.h5", "r")
for k in ["index", "status", "done", "forward_barrier", "backward_barrier", "iterations"]:
    assert np.array_equal(a[k][()], b[k][()]), (k, a[k][()], b[k][()])
for k in a["axes"]:
    assert np.array_equal(a["axes"][k][()], b["axes"][k][()]), k
assert list(a["file"].asstr()[()]) == list(b["file"].asstr()[()])
print("test-slurm: the Slurm sweep's summary equals the local run's, point for point")
EOF
