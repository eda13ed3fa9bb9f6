#!/usr/bin/env bash
# scripts/slurm/bench.sbatch against a real Slurm: installs Debian's slurm-wlm and munge (when
# missing), starts a one-node cluster on this machine (munged, slurmctld, slurmd; no cgroups),
# submits the smoke suite as 2 shards plus the merge, waits, runs the same suite on this machine
# alone, and checks that the two runs are equal as the merge tests check it (report without its
# "Cost" section, plan.json, results.json, the records without their wall-clock fields, the
# plots but cost.svg and mode_secs.svg). The daemons are stopped on the way out, failed or not.
#
#   sudo scripts/slurm/test-cluster.sh         needs root (apt-get, the daemons), the models
#                                              (./scripts/setup-models.sh) and the binary
# Settings (environment): BIN (default target/release/ieve; built with cargo when missing),
# SHARDS (2), SLURM_TEST_TIMEOUT (seconds to wait for the jobs, 900), KEEP=1 (keep the scratch
# folder: the runs, the daemons' logs), WGPU_BACKEND (default vulkan, see below), and the
# models' IEVE_MODELS_DIR / ORT_DYLIB_PATH. About 4 minutes on 2 shared cores.
# Run by scripts/test.sh when CI=true and it runs as root.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
ROOT=$PWD
BIN=${BIN:-target/release/ieve}
SHARDS=${SHARDS:-2}
TIMEOUT=${SLURM_TEST_TIMEOUT:-900}
started=$(date +%s)
say() { printf '[slurm-test %3ss] %s\n' "$(( $(date +%s) - started ))" "$*" >&2; }

[ "$(id -u)" -eq 0 ] || { say "needs root (apt-get, munged, slurmctld, slurmd)"; exit 1; }

# --- the packages --------------------------------------------------------------------------
if ! dpkg -s slurm-wlm munge >/dev/null 2>&1; then
  say "installing slurm-wlm and munge (apt-get)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurm-wlm munge >/dev/null
fi
if [ ! -x "$BIN" ]; then
  say "building $BIN"
  cargo build --release --locked
fi
BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")

# --- the cluster ---------------------------------------------------------------------------
W=$(mktemp -d /tmp/ieve-slurm.XXXXXX)
chmod 755 "$W"
pids=() jobs=()
cleanup() {
  local rc=$? p
  trap - EXIT INT TERM
  if [ ${#jobs[@]} -gt 0 ]; then scancel "${jobs[@]}" 2>/dev/null || true; sleep 1; fi
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  if [ "$rc" -ne 0 ]; then
    say "failed (exit $rc); the daemons' logs:"
    tail -n 15 "$W"/*.log >&2 2>/dev/null || true
  fi
  if [ "${KEEP:-0}" = 1 ] || [ "$rc" -ne 0 ]; then say "kept $W"; else rm -rf "$W"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# munge: reuse a running munged, else start one (as the munge user, as its service does).
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  [ -s /etc/munge/munge.key ] || { mungekey --create 2>/dev/null || /usr/sbin/create-munge-key -f; }
  install -d -o munge -g munge -m 0755 /run/munge
  install -d -o munge -g munge -m 0700 /var/lib/munge /var/log/munge
  say "starting munged"
  setpriv --reuid=munge --regid=munge --init-groups /usr/sbin/munged --foreground \
    > "$W/munged.log" 2>&1 &
  pids+=($!)
  for _ in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
  munge -n | unmunge >/dev/null || { say "munged does not answer"; exit 1; }
fi

node=$(hostname -s)
# The node as slurmd sees it (CPUs, sockets, memory), under this machine's short name.
hw=$(slurmd -C | head -n 1 | sed -E 's/^NodeName=[^ ]+ //; s/ UpTime=.*//')
export SLURM_CONF=$W/slurm.conf
mkdir -p "$W/state" "$W/spool"
cat > "$SLURM_CONF" <<EOF
# A one-node cluster for scripts/slurm/test-cluster.sh (a container: no cgroups).
ClusterName=ieve-test
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/slurmctld.log
SlurmdLogFile=$W/slurmd.log
SlurmctldPort=${SLURMCTLD_PORT:-6817}
SlurmdPort=${SLURMD_PORT:-6818}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
DependencyParameters=kill_invalid_depend
MinJobAge=3600
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$node NodeAddr=127.0.0.1 $hw State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
say "starting slurmctld and slurmd ($node: $hw)"
slurmctld -D -i -f "$SLURM_CONF" > "$W/slurmctld.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do scontrol ping 2>/dev/null | grep -q UP && break; sleep 0.2; done
slurmd -D -f "$SLURM_CONF" -N "$node" > "$W/slurmd.out" 2>&1 &
pids+=($!)
state=""
for _ in $(seq 150); do
  state=$(sinfo -h -n "$node" -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.2
done
[ "$state" = idle ] || { say "node $node is ${state:-unknown}, not idle"; sinfo -R >&2 || true; exit 1; }

# --- the sharded run -----------------------------------------------------------------------
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
# Vulkan only: the GL backend is not needed where Vulkan is (the crash at exit it once took
# part in, issue 19 (1), is fixed by freeing every worker's renderer before returning).
export WGPU_BACKEND=${WGPU_BACKEND:-vulkan}
# A cut-down plan, so that LIMIT and VARIANTS are passed through to the shards too.
LIMIT=9
VARIANTS=shortest-path,ieve-oracle,ieve-gt-semantic-xfeat,mod-iin
cpus=$(sinfo -h -n "$node" -o %c)
per_shard=$(( cpus / SHARDS > 0 ? cpus / SHARDS : 1 ))
say "submitting the smoke suite: $SHARDS shards of $per_shard CPU(s), then the merge"
sharded_started=$(date +%s)
line=$(SUITE=smoke SHARDS=$SHARDS LIMIT=$LIMIT VARIANTS=$VARIANTS OUT="$W/sharded" BIN="$BIN" \
  CPUS=$per_shard MEM=1G TIME=01:00:00 scripts/slurm/bench.sbatch)
echo "$line" >&2
read -r array merge < <(sed -E 's/^submitted array ([0-9]+) .* its merge ([0-9]+):.*/\1 \2/' <<< "$line")
jobs=("$array" "$merge")
job_state() { scontrol -o show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | sort -u | cut -d= -f2 | tr '\n' ' '; }
while :; do
  s=$(job_state "$merge")
  case $s in
    "COMPLETED ") break ;;
    *FAILED*|*CANCELLED*|*TIMEOUT*|*NODE_FAIL*|*OUT_OF_MEMORY*|*BOOT_FAIL*|*DEADLINE*)
      say "merge job $merge: $s; array $array: $(job_state "$array")"
      tail -n 20 "$W"/sharded-shards/slurm-*.out >&2 2>/dev/null || true
      exit 1 ;;
  esac
  reason=$(scontrol -o show job "$array" 2>/dev/null | grep -o -E 'Reason=(PartitionConfig|BadConstraints|PartitionNodeLimit|ReqNodeNotAvail)' | head -n 1 || true)
  if [ -n "$reason" ]; then
    say "array $array cannot run: $reason (it would pend for ever)"; exit 1
  fi
  if [ $(( $(date +%s) - sharded_started )) -gt "$TIMEOUT" ]; then
    say "timed out after ${TIMEOUT}s: array $array: $(job_state "$array"), merge $merge: $s"
    squeue >&2 || true
    exit 1
  fi
  sleep 2
done
jobs=()
sharded_secs=$(( $(date +%s) - sharded_started ))
say "sharded run and merge done in ${sharded_secs}s"

# --- the single-machine run, and the comparison --------------------------------------------
single_started=$(date +%s)
"$BIN" bench run --suite smoke --limit "$LIMIT" --variants "$VARIANTS" --out "$W/single" \
  > "$W/single.out" 2> "$W/single.err" ||
  { tail -n 20 "$W/single.err" >&2; exit 1; }
single_secs=$(( $(date +%s) - single_started ))
say "single-machine run done in ${single_secs}s"

python3 - "$W/single" "$W/sharded" <<'EOF'
"""The equality of bench/tests/runs.rs (assert_same_run) on two run folders."""
import json, pathlib, sys

a, b = map(pathlib.Path, sys.argv[1:])
COST = "## Cost (wall clock)"
bad = []

def report(d):
    md = (d / "report.md").read_text()
    return md[: md.find(COST)] if COST in md else md

def records(d, variant):
    out = {}
    for line in (d / variant / "episodes.jsonl").read_text().splitlines():
        r = json.loads(line)
        r.pop("cost", None)
        r.pop("wall_secs", None)
        out[(r["scene_id"], r["episode_id"])] = r
    return out

if report(a) != report(b):
    bad.append("report.md (without its Cost section)")
for f in ["plan.json", "results.json"]:
    if (a / f).read_bytes() != (b / f).read_bytes():
        bad.append(f)
plan = json.loads((a / "plan.json").read_text())
episodes = 0
for v in plan["suite"]["variants"]:
    ra, rb = records(a, v["name"]), records(b, v["name"])
    episodes += len(ra)
    if ra != rb:
        keys = sorted(k for k in ra.keys() | rb.keys() if ra.get(k) != rb.get(k))
        bad.append(f"{v['name']}/episodes.jsonl: {len(keys)} records differ, first {keys[0]}")
for f in sorted((a / "plots").iterdir()):
    if f.name in ("cost.svg", "mode_secs.svg"):
        continue
    if f.read_bytes() != (b / "plots" / f.name).read_bytes():
        bad.append(f"plots/{f.name}")
if bad:
    sys.exit("the merged run differs from the single-machine run: " + "; ".join(bad))
print(f"equal: {len(plan['suite']['variants'])} variants, {episodes} records, report, plan, "
      f"results, plots", file=sys.stderr)
EOF
say "passed: sharded ${sharded_secs}s, single ${single_secs}s, $(( $(date +%s) - started ))s in all"
