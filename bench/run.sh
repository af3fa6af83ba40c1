#!/usr/bin/env bash
# Records one benchmark run as bench/results/NAME.json (then: scripts/render_bench.py).
#
#   bench/run.sh NAME -- build/bin/deform_bench_core --benchmark_filter=... [--benchmark_repetitions=5]
#   bench/run.sh NAME -- build/bin/deformctl replay SCENARIO ... --report {report}
#
# A Google Benchmark command (deform_bench_*) gets --benchmark_out=bench/results/NAME.json in its
# own JSON format, with machine and commit in its "context" (--benchmark_context), next to what
# the library records there (date, host_name, num_cpus, mhz_per_cpu, caches, load_avg). The exact
# command is added to "context" afterwards: --benchmark_context splits its value on ',' and '=',
# which commands contain. Any other command must write a JSON report to the path it is given as
# {report}; it is saved as {"context": {machine, commit, date, command, ...}, "report": ...}.
# BENCH_NOTE="..." adds a free-text "note" (e.g. what else ran on the machine).
set -euo pipefail
cd "$(dirname "$0")/.."
[[ $# -ge 3 && $2 == -- ]] || { echo "usage: bench/run.sh NAME -- COMMAND..." >&2; exit 2; }
name=$1
shift 2
mkdir -p bench/results
out=bench/results/$name.json
commit=$(git rev-parse --short HEAD)
# Uncommitted changes outside bench/results make the commit an approximation: say so.
if [[ -n $(git status --porcelain -- . ':!bench/results') ]]; then commit="$commit+dirty"; fi
cpu=$(lscpu | sed -n 's/^Model name: *//p' | head -1)
machine="$cpu, $(nproc) cores, $(. /etc/os-release && echo "$PRETTY_NAME"), $(uname -r)"
command=$(python3 -c 'import shlex, sys; print(shlex.join(sys.argv[1:]))' "$@")

if [[ $(basename "$1") == deform_bench_* ]]; then
  "$@" --benchmark_out="$out" --benchmark_out_format=json \
    --benchmark_context="commit=$commit" >&2
  python3 - "$out" "$machine" "$command" "${BENCH_NOTE:-}" <<'EOF'
import json, sys
path, machine, command, note = sys.argv[1:]
with open(path) as f:
    run = json.load(f)
run["context"].update(machine=machine, command=command, **({"note": note} if note else {}))
with open(path, "w") as f:
    json.dump(run, f, indent=2)
    f.write("\n")
EOF
else
  tmp=$(mktemp --suffix=.json)
  trap 'rm -f "$tmp"' EXIT
  args=()
  for a in "$@"; do args+=("${a//\{report\}/$tmp}"); done
  [[ " ${args[*]} " == *" $tmp "* ]] || { echo "run.sh: the command has no {report} argument" >&2; exit 2; }
  date=$(date -u +%Y-%m-%dT%H:%M:%SZ)
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  "${args[@]}" >&2
  python3 - "$tmp" "$out" "$machine" "$commit" "$date" "$command" "$load" "${BENCH_NOTE:-}" <<'EOF'
import json, sys
tmp, out, machine, commit, date, command, load, note = sys.argv[1:]
with open(tmp) as f:
    report = json.load(f)
context = {"machine": machine, "commit": commit, "date": date, "command": command,
           "load_avg": [float(x) for x in load.split()]}
if note:
    context["note"] = note
with open(out, "w") as f:
    json.dump({"context": context, "report": report}, f, indent=2)
    f.write("\n")
EOF
fi
echo "wrote $out" >&2
