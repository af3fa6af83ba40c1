#!/usr/bin/env bash
# Measures what a replica's death costs: a replicated layout on loopback (scripts/cluster.sh),
# `deformctl load` through the balancer, and the replica holding the most sessions killed with
# SIGKILL in the middle of the run. The report is the load report (its "reconnections" hold the
# failover pauses: from the broken stream to the first frame of the restored session) plus the
# layout's figures. For bench/run.sh:
#
#   bench/run.sh failover-armadillo-wave -- scripts/failover.sh \
#     ../shared/scenarios/armadillo-wave.json --sessions 3 --report '{report}'
#
# Options: --sessions N (3), --replicas N (3), --duration S (12), --kill-after S (5), --rate R
# (updates per second per session, 30), --method M, --report FILE (required).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
DEFORMCTL=${DEFORMCTL:-$root/build/bin/deformctl}
scenario="" sessions=3 replicas=3 duration=12 kill_after=5 rate=30 method="" report=""
while [[ $# -gt 0 ]]; do
  case $1 in
    --sessions) sessions=$2; shift 2 ;;
    --replicas) replicas=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --kill-after) kill_after=$2; shift 2 ;;
    --rate) rate=$2; shift 2 ;;
    --method) method=$2; shift 2 ;;
    --report) report=$2; shift 2 ;;
    -h | --help) sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) scenario=$1; shift ;;
  esac
done
[[ -n $scenario && -n $report ]] || { echo "usage: failover.sh SCENARIO --report FILE [options]" >&2; exit 2; }

dir=$(mktemp -d /tmp/deform-failover.XXXXXX)
trap '"$root/scripts/cluster.sh" down --dir "$dir" >/dev/null 2>&1 || true' EXIT
"$root/scripts/cluster.sh" up --dir "$dir" --replicas "$replicas" -- \
  --snapshot-interval-ms 100 --lease-ms 1000 >&2
# shellcheck disable=SC1091
source "$dir/cluster.env"

load_args=(load "$scenario" --sessions "$sessions" --duration "$duration" --rate "$rate"
  --quiet --report "$dir/load.json")
[[ -n $method ]] && load_args+=(--method "$method")
"$DEFORMCTL" --server "$BALANCER" --retry-for 60 "${load_args[@]}" >&2 &
load_pid=$!

# Sessions replica K holds (0 when it does not answer).
held() {
  local var=REPLICA_$1
  "$DEFORMCTL" --server "${!var}" --retry-for 0 sessions --json 2>/dev/null |
    python3 -c 'import json, sys; print(len(json.load(sys.stdin)))' 2>/dev/null || echo 0
}

# Kill after the sessions are created and streaming: wait until they are all listed, then for
# --kill-after seconds.
for _ in $(seq 600); do
  total=0
  for k in $(seq "$REPLICAS"); do total=$((total + $(held "$k"))); done
  ((total >= sessions)) && break
  sleep 0.1
done
sleep "$kill_after"
counts=() busiest=1 most=-1
for k in $(seq "$REPLICAS"); do
  n=$(held "$k")
  counts+=("$n")
  if ((n > most)); then most=$n busiest=$k; fi
done
echo "sessions per replica: ${counts[*]}; killing replica $busiest" >&2
kill -9 "$(cat "$dir/replica-$busiest.pid")"
rc=0
wait "$load_pid" || rc=$?
python3 - "$dir/load.json" "$report" "$busiest" "${counts[*]}" "$rc" <<'EOF'
import json, sys
load, out, busiest, counts, rc = sys.argv[1:]
report = json.load(open(load))
report["failover"] = {"killed_replica": int(busiest),
                      "sessions_per_replica_before": [int(c) for c in counts.split()],
                      "sessions_moved": int(counts.split()[int(busiest) - 1]),
                      "load_exit_code": int(rc)}
json.dump(report, open(out, "w"), indent=2)
EOF
echo "failover: $(python3 -c 'import json, sys; r = json.load(open(sys.argv[1])); print(r["reconnections"], r["errors"] if "errors" in r else "")' "$report")" >&2
exit "$rc"
