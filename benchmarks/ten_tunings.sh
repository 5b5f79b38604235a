#!/usr/bin/env bash
# The ten cases of the paper's gain tables (six species at w0 = 0.2, the hawkmoth at five w0), tuned by
# `hoverfmu tune-pid --native` at its defaults (CMA-ES with restarts in log10 gains, at most 3000
# evaluations, seed 0) or with the options after OUT_DIR (e.g. `--algorithm ga`: the authors' GA and
# budget), one after the other on one local cluster of a `dask scheduler` and two `dask worker` processes,
# the four hardest cases first (where a search ended above the paper's gains' cost); prints each case's
# time, CPU time of its evaluations and cost, the load average, and the totals.  Each case resumes from its checkpoint.  docs/tuning.md has a run.
# Usage: benchmarks/ten_tunings.sh [--dry-run] [OUT_DIR [TUNE-PID OPTIONS ...]]   (default out/ten_tunings;
#        run from the repository)   --dry-run: print the ten tune-pid commands, start and write nothing
set -euo pipefail
bin="$(cd "$(dirname "$0")/.." && pwd)/.venv/bin"
cases=("hawkmoth -0.1" "cranefly 0.2" "hawkmoth -0.2" "hawkmoth -0.3" "hawkmoth 0.2" "bumblebee 0.2"
       "dragonfly 0.2" "hoverfly 0.2" "hummingbird 0.2" "hawkmoth 0.3")
dry_run=""
case "${1:-}" in
    -h|--help) sed -n '2,/^set -/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    --dry-run) dry_run=echo; shift ;;
    -*) echo "ten_tunings.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
esac
target="${1:-out/ten_tunings}"
options=("${@:2}")
tune() { $dry_run "$bin/hoverfmu" tune-pid --species "$1" --w0 "$2" --native --scheduler "$3" --out "$4/$1_$2" \
    ${options[@]+"${options[@]}"}; }
if [ -n "$dry_run" ]; then
    for case in "${cases[@]}"; do tune $case ADDRESS "$target"; done
    exit 0
fi
out="$(mkdir -p "$target" && cd "$target" && pwd)"
load() { cut -d' ' -f1-3 /proc/loadavg; }
"$bin/python" -m dask scheduler --scheduler-file "$out/scheduler.json" --port 0 --no-dashboard \
    > "$out/scheduler.log" 2>&1 &
scheduler=$!
workers=()
# the workers first, then the scheduler: a worker whose scheduler goes with it spends its shutdown retrying
# the connection until its nanny kills it, and a killed worker leaves its unpacked FMUs in the temporary folder
stop() {
    kill "${workers[@]}" 2>/dev/null || true
    wait "${workers[@]}" 2>/dev/null || true
    kill "$scheduler" 2>/dev/null || true
    wait "$scheduler" 2>/dev/null || true
}
trap stop EXIT
until grep -q address "$out/scheduler.json" 2>/dev/null; do sleep 0.2; done
address=$("$bin/python" -c "import json, sys; print(json.load(open(sys.argv[1]))['address'])" "$out/scheduler.json")
for n in 1 2; do
    "$bin/python" -m dask worker "$address" --nthreads 1 --no-dashboard --name "w$n" > "$out/worker$n.log" 2>&1 &
    workers+=($!)
done
start=$(date +%s)
total_cpu=0
echo "ten tunings, $(date -u '+%Y-%m-%d %H:%M') UTC, $(nproc) cores; load average $(load)"
for case in "${cases[@]}"; do
    set -- $case
    began=$(date +%s)
    status=0
    tune "$1" "$2" "$address" "$out" > "$out/$1_$2.log" 2>&1 || status=$?  # 1: no candidate completed; the log says so
    cpu=$("$bin/python" -c "import json, sys; print(round(json.load(open(sys.argv[1]))['cpu_s']))" \
        "$out/$1_$2/best_gains.json" 2>/dev/null || echo "?")
    if [[ $cpu =~ ^[0-9]+$ ]]; then total_cpu=$(( total_cpu + cpu )); fi
    echo "$1, w0 = $2: exit $status, $(( $(date +%s) - began )) s, CPU $cpu s, $(grep -o 'cost [0-9.e+-]* m^2 ([0-9]* runs' "$out/$1_$2.log" | head -1 || true)); load average $(load)"
done
echo "total $(( $(date +%s) - start )) s, CPU of the evaluations $total_cpu s; load average at the end $(load)"
