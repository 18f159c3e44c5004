#!/usr/bin/env bash
# A sweep split over a real single-node Slurm cluster equals the single-process sweep (issue 13
# item 3), called by .ci/run after the cargo tests. Installs Debian's slurm-wlm and munge if
# missing (CI runs as root), starts munged (unless one runs already), slurmctld and slurmd with a
# minimal configuration of its own (SLURM_CONF in a scratch folder; /etc/slurm is not touched),
# submits the shipped deploy/slurm scripts over a small sweep with `--wait`, compares the merged
# report with a single `ridesim compare` of the same sweep (tests/slurm/same_report.py), checks
# the Kubernetes manifests against the API schemas (kubernetes-validate from PyPI), and stops every daemon it started, by pid.
set -euo pipefail
cd "$(dirname "$0")/../.."
root="$(pwd)"
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  echo "== slurm: install slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge python3-yaml >/dev/null
fi
if ! python3 -c 'import yaml' 2>/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends python3-yaml >/dev/null
fi
cargo build --release --locked --quiet
bin="$root/${CARGO_TARGET_DIR:-target}/release/ridesim"

d="$(mktemp -d /tmp/ridesim-slurm.XXXXXX)"
chmod 755 "$d"
started_munged=""
stop() {
  local rc=$?
  for p in slurmd slurmctld; do
    if [ -f "$d/$p.pid" ]; then
      kill "$(cat "$d/$p.pid")" 2>/dev/null || true
    fi
  done
  if [ -n "$started_munged" ] && [ -f /run/munge/munged.pid ]; then
    kill "$(cat /run/munge/munged.pid)" 2>/dev/null || true
  fi
  sleep 1
  if [ "$rc" -ne 0 ]; then
    for f in "$d"/log/*.log "$d"/work/logs/*.out; do
      [ -f "$f" ] && { echo "--- $f"; tail -n 30 "$f"; }
    done
  fi
  rm -rf "$d"
  exit "$rc"
}
trap stop EXIT

# munge: the authentication Slurm's daemons and clients share.
mkdir -p /run/munge /var/lib/munge /var/log/munge /etc/munge
if ! pgrep -x munged >/dev/null; then
  if [ ! -f /etc/munge/munge.key ]; then
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
  fi
  chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
  chmod 400 /etc/munge/munge.key
  su -s /bin/sh munge -c munged # munged refuses to run as root
  started_munged=1
fi

host="$(hostname)"
mkdir -p "$d"/{spool,state,log}
export SLURM_CONF="$d/slurm.conf"
# The node's memory as slurmd sees it, less a margin (a RealMemory above it drains the node);
# memory is a scheduled resource, as on a real cluster (the sbatch scripts ask for it).
mem_mb=$(( $(awk '/^MemTotal:/ {print int($2 / 1024)}' /proc/meminfo) - 256 ))
cat >"$SLURM_CONF" <<EOF
ClusterName=ridesim-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/log/slurmctld.log
SlurmdLogFile=$d/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
NodeName=$host CPUs=$(nproc) RealMemory=$mem_mb State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
echo "== slurm: start slurmctld and slurmd ($(sbatch --version))"
slurmctld
slurmd
for _ in $(seq 1 30); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qx idle; then break; fi
  sleep 1
done
sinfo -h -o '%T' | grep -qx idle || { echo "slurm: the node never became idle" >&2; sinfo >&2; exit 1; }

# A small sweep: 2 tire sets x 2 classes x 2 speeds x 2 seeds x 2 model forms = 32 runs and the
# envelope, in 3 shards of one core each (so two run at once on this node).
sweep=(--scenarios 1,9 --classes B,D --speeds-kmh 60,100 --seeds 1,2 --length-m 300
  --models paper,footprint)
echo "== slurm: submit deploy/slurm/submit.sh --shards 3 --wait"
ids=$(RIDESIM="$bin" bash deploy/slurm/submit.sh --shards 3 --work "$d/work" --wait \
  --sbatch --cpus-per-task=1 -- "${sweep[@]}")
echo "slurm: jobs $ids"
n=$(find "$d/work/shards" -name 'shard-*-of-3.json' | wc -l)
[ "$n" -eq 3 ] || { echo "slurm: expected 3 shard files, found $n" >&2; exit 1; }
[ -f "$d/work/report/summary.json" ] || { echo "slurm: the merge wrote no report" >&2; exit 1; }

echo "== slurm: the same sweep in one process"
"$bin" --quiet compare "${sweep[@]}" --out "$d/single"
python3 tests/slurm/same_report.py "$d/single" "$d/work/report"

# A merge refuses an incomplete sweep: drop one shard, name the run that is missing.
rm "$d/work/shards/shard-1-of-3.json"
if "$bin" --quiet compare merge "$d"/work/shards/*.json --out "$d/partial" 2>"$d/err"; then
  echo "slurm: merge of 2 of 3 shards succeeded" >&2
  exit 1
fi
grep -q "run" "$d/err" || { echo "slurm: merge error names no run: $(cat "$d/err")" >&2; exit 1; }
[ ! -e "$d/partial" ] || { echo "slurm: a refused merge left $d/partial" >&2; exit 1; }
echo "slurm: an incomplete merge is refused: $(head -c 300 "$d/err")"

echo "== slurm: the Kubernetes manifests parse"
python3 - "$root/deploy/k8s/compare-indexed-job.yaml" <<'EOF'
import sys, yaml
docs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
kinds = [d["kind"] for d in docs]
assert kinds.count("Job") == 2 and "PersistentVolumeClaim" in kinds, kinds
shard = next(d for d in docs if d["kind"] == "Job" and d["spec"].get("completionMode") == "Indexed")
n = shard["spec"]["completions"]
env = {e["name"]: e.get("value") for e in shard["spec"]["template"]["spec"]["containers"][0]["env"]}
assert env["RIDESIM_SHARD_COUNT"] == str(n), (env, n)
merge = next(d for d in docs if d["kind"] == "Job" and d is not shard)
pod = merge["spec"]["template"]["spec"]
for c in pod.get("initContainers", []) + pod["containers"]:
    counts = [e["value"] for e in c["env"] if e["name"] == "RIDESIM_SHARD_COUNT"]
    assert counts == [str(n)], (c["name"], counts, n)
print(f"k8s: {kinds}; Indexed Job of {n} completions, RIDESIM_SHARD_COUNT={n}")
EOF
# The manifests against the Kubernetes API schemas (strict: no unknown field), offline.
python3 -m venv "$d/kv"
"$d/kv/bin/pip" install -q --disable-pip-version-check kubernetes-validate
for v in 1.27.0 1.37.0; do
  "$d/kv/bin/kubernetes-validate" --strict --quiet -k "$v" deploy/k8s/compare-indexed-job.yaml
done
echo "k8s: deploy/k8s/compare-indexed-job.yaml validates against Kubernetes 1.27 and 1.37"
echo "== slurm: ok"
