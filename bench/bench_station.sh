#!/usr/bin/env bash
# Station batch throughput (docs/station.md): the virtual station's videos through the built-in engine and through
# Snakemake on 1 and 2 cores, the survey done once beforehand and copied, so that only the per-video steps count.
# Prints seconds per video, videos per hour per core, and Snakemake's overhead per video against the built-in engine.
#
#   bench/bench_station.sh [BUILD_DIR] [WORK_DIR]
set -euo pipefail
BUILD=$(cd "${1:-build}" && pwd)
WORK=${2:-/tmp/rivermetry-bench-station}
RM=$BUILD/apps/rivermetry
mkdir -p "$WORK"
if [ ! -f "$WORK/sim/truth/station.json" ]; then
  echo "simulating the station into $WORK/sim ..."
  "$RM" simulate --preset station --out "$WORK/sim" > "$WORK/simulate.log" 2>&1
fi
station() {  # station NAME OUT: a copy of the simulated station.yaml writing to OUT
  sed "s#output_dir: station_out#output_dir: $2#" "$WORK/sim/station.yaml" > "$WORK/sim/$1.yaml"
  echo "$WORK/sim/$1.yaml"
}
S=$(station bench_survey "$WORK/survey_out")
rm -rf "$WORK/survey_out"
t0=$(date +%s.%N); "$RM" batch "$S" --step survey > "$WORK/survey.log" 2>&1; t1=$(date +%s.%N)
echo "survey stages: $(awk "BEGIN{printf \"%.1f\", $t1-$t0}") s"
N=$("$RM" batch "$S" --list-videos 2>/dev/null | wc -l)
run() {  # run LABEL CORES ARGS...: the videos + collect on a fresh copy of the survey
  local label=$1 cores=$2; shift 2
  local out=$WORK/out_$label
  rm -rf "$out"; mkdir -p "$out"; cp -a "$WORK/survey_out/survey" "$out/"
  local f; f=$(station "bench_$label" "$out")
  local a b; a=$(date +%s.%N); "$RM" batch "$f" "$@" > "$out.log" 2>&1; b=$(date +%s.%N)
  awk -v l="$label" -v s="$(awk "BEGIN{print $b-$a}")" -v n="$N" -v c="$cores" \
    'BEGIN{printf "%-22s %3d videos in %6.1f s: %5.2f s per video, %6.0f videos per hour per core\n", l, n, s, s/n, 3600*n/s/c}'
  echo "$(awk "BEGIN{print $b-$a}")" > "$out.seconds"
}
run local 1
run snakemake_1core 1 --engine snakemake --cores 1
run snakemake_2cores 2 --engine snakemake --cores 2
awk -v a="$(cat "$WORK/out_local.seconds")" -v b="$(cat "$WORK/out_snakemake_1core.seconds")" -v n="$N" \
  'BEGIN{printf "Snakemake on 1 core against the built-in engine: %+.1f %% per video (%+.2f s)\n", 100*(b/a-1), (b-a)/n}'
for l in snakemake_1core snakemake_2cores; do
  if cmp -s <(cut -d, -f1-14 "$WORK/out_local/timeseries.csv") <(cut -d, -f1-14 "$WORK/out_$l/timeseries.csv"); then
    echo "$l: time series identical to the built-in engine's"
  else
    echo "$l: time series DIFFERS from the built-in engine's"; exit 1
  fi
done
