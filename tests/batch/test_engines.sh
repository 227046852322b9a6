#!/usr/bin/env bash
# The batch engines (scripts/station.smk, scripts/snakemake/*) run with tests/batch/fake_rivermetry.py in place
# of rivermetry (docs/batch_engines.md).
#
#   tests/batch/test_engines.sh local [WORKDIR]     Snakemake on this machine (< 30 s); fails without snakemake (install_deps.sh installs it)
#   tests/batch/test_engines.sh slurm [WORKDIR]     opt-in (RIVERMETRY_SLURM_TESTS=1, else exit 77): starts the local
#                                                   Slurm (scripts/slurm_local.sh) unless one runs, runs both profiles,
#                                                   stops it again if it started it
#   tests/batch/test_engines.sh measure [WORKDIR]   per-job overhead, local Snakemake and both Slurm profiles
#                                                   (needs a running scripts/slurm_local.sh)
# Exit 0 pass, 1 fail, 77 skipped (CTest: SKIP_RETURN_CODE 77).
set -uo pipefail

HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
FAKE=$HERE/fake_rivermetry.py
SMK=$ROOT/scripts/station.smk
MODE=${1:-local}
WORK=${2:-$(mktemp -d /tmp/rivermetry-batch-test.XXXXXX)}
N_VIDEOS=6
FAILS=0

say() { echo "== $*"; }
ok() { echo "   ok: $*"; }
bad() { echo "   FAIL: $*"; FAILS=$((FAILS + 1)); }
check() { local what=$1; shift; if "$@"; then ok "$what"; else bad "$what"; fi; }
skip() { echo "SKIPPED: $*"; exit 77; }
calc() { awk "BEGIN { printf \"%.2f\", $1 }"; }

# make_station DIR: a station with N_VIDEOS (empty) videos, v3 fails on purpose (done.json "failed", exit 0)
make_station() {
  mkdir -p "$1/videos"
  for i in $(seq "$N_VIDEOS"); do : > "$1/videos/v$i.mp4"; done
  printf 'output_dir: out\nvideos:\n  - videos/*.mp4\n' > "$1/station.yaml"
}

# smk DIR ARGS...: the station's snakemake run (the command line docs/batch_engines.md gives)
smk() {
  local d=$1; shift
  snakemake --snakefile "$SMK" --directory "$d/out" \
    --config station="$d/station.yaml" rivermetry="$FAKE" output_dir="$d/out" \
    --keep-going --rerun-incomplete --rerun-triggers input "$@"
}

starts() { grep -c "^start $1" "$2" 2>/dev/null || true; }  # starts STEP LOG
ran() { grep '^start' "$1" 2>/dev/null | awk '{print $2 ($3 == "-" ? "" : ":" $3)}' | sort | tr '\n' ' ' | sed 's/ $//'; }
max_parallel() {  # the most video steps running at once, from the start/end lines
  grep -E '^(start|end) video' "$1" | sort -k4,4n | awk '$1 == "start" {n++; if (n > m) m = n} $1 == "end" {n--} END {print m + 0}'
}
results() { (cd "$1/out" && find . -path ./.snakemake -prune -o -path ./logs -prune -o -type f -print | sort | xargs sha256sum); }

export FAKE_RM_FAIL=v3 FAKE_RM_SLEEP=${FAKE_RM_SLEEP:-0.3}
unset FAKE_RM_CRASH FAKE_RM_LINGER

test_local() {
  # snakemake is one of scripts/install_deps.sh's packages: missing, the install is broken (a failure, not a skip)
  command -v snakemake >/dev/null || { echo "FAIL: snakemake is not installed (scripts/install_deps.sh)"; exit 1; }
  local d=$WORK/local L=$WORK/local/calls.log t0 rc
  rm -rf "$d"; make_station "$d"; export FAKE_RM_LOG=$L
  t0=$(date +%s.%N)

  say "1. first run, --cores 2"
  smk "$d" --cores 2 > "$d/run1.log" 2>&1; rc=$?
  check "exit 0" test $rc -eq 0
  check "survey once, each video once, collect once" \
    test "$(ran "$L")" = "collect survey video:v1 video:v2 video:v3 video:v4 video:v5 video:v6"
  check "two videos at a time (max parallel $(max_parallel "$L"))" test "$(max_parallel "$L")" -eq 2
  check "the failed video has done.json status failed" grep -q '"status": "failed"' "$d/out/videos/v3/done.json"
  check "timeseries.csv has the 5 good videos" test "$(tail -n +2 "$d/out/timeseries.csv" | wc -l)" -eq 5
  check "the report names the failed video" grep -q 'failed: v3' "$d/out/report/station.html"
  results "$d" > "$WORK/local.sha"

  say "2. a second run does nothing, also with every marker newer (touched, or rewritten with the same bytes)"
  touch "$d/out/videos"/*/done.json "$d/out/timeseries.csv"
  cp "$d/out/survey/done.json" "$d/survey.json"; cat "$d/survey.json" > "$d/out/survey/done.json"
  : > "$L"; smk "$d" --cores 2 > "$d/run2.log" 2>&1; rc=$?
  check "exit 0, 'Nothing to be done'" test $rc -eq 0 -a "$(grep -c 'Nothing to be done' "$d/run2.log")" -eq 1
  check "no step ran" test -z "$(ran "$L")"
  echo '{"status": "ok", "new_survey": true}' > "$d/out/survey/done.json"
  smk "$d" --cores 2 -n > "$d/run2n.log" 2>&1
  check "a changed survey marker would rerun all $N_VIDEOS videos (dry run)" \
    test "$(grep -c 'Updated input files: survey/done.json' "$d/run2n.log")" -eq "$N_VIDEOS"
  cp "$d/survey.json" "$d/out/survey/done.json"

  say "3. a deleted done.json reruns that video and collect only"
  rm "$d/out/videos/v2/done.json"
  : > "$L"; smk "$d" --cores 2 > "$d/run4.log" 2>&1; rc=$?
  check "exit 0" test $rc -eq 0
  check "ran: $(ran "$L")" test "$(ran "$L")" = "collect video:v2"
  check "results as after the first run" cmp -s <(results "$d") "$WORK/local.sha"

  say "4. a crashing video (exit 1) stops neither the others nor a later collect"
  rm "$d/out/videos/v1/done.json" "$d/out/videos/v6/done.json"
  : > "$L"; FAKE_RM_CRASH=v6 smk "$d" --cores 2 > "$d/run5.log" 2>&1; rc=$?
  check "exit != 0" test $rc -ne 0
  check "v1 still ran and finished" test -e "$d/out/videos/v1/done.json"
  check "v6 has no done.json" test ! -e "$d/out/videos/v6/done.json"
  check "collect did not run" test "$(starts collect "$L")" -eq 0
  : > "$L"; smk "$d" --cores 2 > "$d/run5b.log" 2>&1; rc=$?
  check "the rerun: exit 0, ran $(ran "$L")" test $rc -eq 0 -a "$(ran "$L")" = "collect video:v6"
  check "results as after the first run" cmp -s <(results "$d") "$WORK/local.sha"

  say "5. a run killed with SIGKILL resumes (stale lock: --unlock)"
  rm "$d/out/videos"/{v1,v4,v5}/done.json
  : > "$L"
  FAKE_RM_SLEEP=5 setsid bash -c "$(declare -f smk); SMK='$SMK' FAKE='$FAKE'; smk '$d' --cores 2" > "$d/run6.log" 2>&1 &
  local pg=$! i
  for i in $(seq 100); do [[ $(starts video "$L") -ge 2 ]] && break; sleep 0.1; done
  kill -KILL -- "-$pg"; wait "$pg" 2>/dev/null
  check "killed while two videos ran" test "$(starts video "$L")" -eq 2
  smk "$d" --cores 2 > "$d/run6a.log" 2>&1
  check "the next run refuses the stale lock" grep -q 'Directory cannot be locked' "$d/run6a.log"
  smk "$d" --unlock > /dev/null 2>&1
  : > "$L"; smk "$d" --cores 2 > "$d/run6b.log" 2>&1; rc=$?
  check "after --unlock: exit 0, ran $(ran "$L")" test $rc -eq 0 -a "$(ran "$L")" = "collect video:v1 video:v4 video:v5"
  check "results as after the first run" cmp -s <(results "$d") "$WORK/local.sha"

  say "6. killed after done.json was written but before Snakemake saw the job end (incomplete metadata)"
  rm "$d/out/videos/v4/done.json"
  : > "$L"
  FAKE_RM_LINGER=5 setsid bash -c "$(declare -f smk); SMK='$SMK' FAKE='$FAKE'; smk '$d' --cores 2" > "$d/run7.log" 2>&1 &
  pg=$!
  for i in $(seq 100); do grep -q '^end video v4' "$L" 2>/dev/null && break; sleep 0.1; done
  kill -KILL -- "-$pg"; wait "$pg" 2>/dev/null
  smk "$d" --unlock > /dev/null 2>&1
  check "done.json exists, Snakemake calls it incomplete" test -e "$d/out/videos/v4/done.json" -a -n "$(ls "$d/out/.snakemake/incomplete")"
  snakemake --snakefile "$SMK" --directory "$d/out" --config station="$d/station.yaml" rivermetry="$FAKE" \
    output_dir="$d/out" --cores 2 -n > "$d/run7a.log" 2>&1
  check "without --rerun-incomplete Snakemake stops (IncompleteFilesException)" grep -q 'IncompleteFilesException' "$d/run7a.log"
  : > "$L"; smk "$d" --cores 2 > "$d/run7b.log" 2>&1; rc=$?
  check "with it: exit 0, ran $(ran "$L")" test $rc -eq 0 -a "$(ran "$L")" = "collect video:v4"
  check "results as after the first run" cmp -s <(results "$d") "$WORK/local.sha"

  say "7. the fake's built-in local engine gives the same results"
  local e=$WORK/local-engine; rm -rf "$e"; make_station "$e"
  FAKE_RM_LOG=/dev/null "$FAKE" batch "$e/station.yaml" > /dev/null 2>&1
  check "identical to Snakemake's" cmp -s <(results "$e") "$WORK/local.sha"

  echo "local: $(calc "$(date +%s.%N) - $t0") s"
}

# run_profile NAME: the station through scripts/snakemake/NAME on the running Slurm; compares with local.sha
run_profile() {
  local p=$1 d=$WORK/$1 L=$WORK/$1/calls.log rc ids id st t0 t1
  rm -rf "$d"; make_station "$d"; export FAKE_RM_LOG=$L
  say "profile $p: first run"
  t0=$(date +%s.%N)
  smk "$d" --profile "$ROOT/scripts/snakemake/$p" > "$d/run1.log" 2>&1; rc=$?
  t1=$(date +%s.%N)
  check "exit 0 ($(calc "$t1 - $t0") s)" test $rc -eq 0
  ids=$(grep -oE "SLURM jobid [0-9]+|external jobid '[0-9]+" "$d/run1.log" | grep -oE '[0-9]+$' | sort -n | tr '\n' ' ')
  check "8 Slurm jobs (survey, 6 videos, collect): $ids" test "$(wc -w <<< "$ids")" -eq 8
  local states=""
  for id in $ids; do
    st=$(scontrol -o show job "$id" 2>/dev/null | grep -oE 'JobState=[A-Z_]+' | cut -d= -f2)
    states+="${st:-gone} "
  done
  check "all COMPLETED: $states" test -z "$(tr ' ' '\n' <<< "$states" | grep -v '^COMPLETED$' | grep .)"
  check "the results are identical to the local Snakemake run" cmp -s <(results "$d") "$WORK/local.sha"
  check "the videos ran in Slurm jobs (SLURM_JOB_ID in their logs)" grep -q 'SLURM_JOB_ID=[0-9]' "$d/out/logs/video/v1.log"
  : > "$L"; smk "$d" --profile "$ROOT/scripts/snakemake/$p" > "$d/run2.log" 2>&1
  check "a second run does nothing" test -z "$(ran "$L")" -a "$(grep -c 'Nothing to be done' "$d/run2.log")" -eq 1
  rm "$d/out/videos/v5/done.json"
  : > "$L"; smk "$d" --profile "$ROOT/scripts/snakemake/$p" > "$d/run3.log" 2>&1; rc=$?
  check "a deleted done.json: ran $(ran "$L")" test $rc -eq 0 -a "$(ran "$L")" = "collect video:v5"
}

test_slurm() {
  [[ ${RIVERMETRY_SLURM_TESTS:-0} == 1 ]] || skip "the Slurm test is opt-in: RIVERMETRY_SLURM_TESTS=1"
  command -v snakemake >/dev/null || skip "snakemake is not installed"
  command -v slurmctld >/dev/null && command -v munged >/dev/null || skip "slurm-wlm and munge are not installed"
  local started=0
  eval "$("$ROOT/scripts/slurm_local.sh" env)"
  if ! "$ROOT/scripts/slurm_local.sh" status > /dev/null 2>&1; then
    "$ROOT/scripts/slurm_local.sh" start > /dev/null || { bad "scripts/slurm_local.sh start"; return; }
    started=1
  fi
  export USER=${USER:-$(id -un)}  # 7.21's --slurm executor reads $USER (KeyError without it)
  # the local run to compare with
  test_local > "$WORK/local-for-slurm.log" 2>&1 || true
  [[ -s $WORK/local.sha ]] || bad "the local run to compare with"
  say "sbatch and srun"
  check "sbatch --wrap hostname" test -n "$(sbatch --parsable --wait -o "$WORK/hostname.out" --wrap hostname 2>/dev/null)" \
    -a "$(cat "$WORK/hostname.out" 2>/dev/null)" = "$(hostname)"
  check "srun -n1 true" srun -n1 true
  run_profile slurm
  run_profile slurm-executor
  (( started )) && "$ROOT/scripts/slurm_local.sh" stop
}

# measure: per-job overhead with one job at a time: (time from the survey's end to collect's start) / videos - work
measure_one() {
  local name=$1; shift
  local d=$WORK/m-${name//[^a-z0-9]/_} s_end c_start
  local L=$d/calls.log
  rm -rf "$d"; make_station "$d"; export FAKE_RM_LOG=$L
  smk "$d" "$@" > "$d/run.log" 2>&1 || { bad "$name run"; return; }
  s_end=$(awk '$1 == "end" && $2 == "survey" {print $4}' "$L")
  c_start=$(awk '$1 == "start" && $2 == "collect" {print $4}' "$L")
  printf '%-40s %6.2f s per video job (one at a time, %s s of work each)\n' "$name" \
    "$(calc "($c_start - $s_end) / $N_VIDEOS - $FAKE_RM_SLEEP")" "$FAKE_RM_SLEEP"
}

test_measure() {
  export FAKE_RM_SLEEP=1 USER=${USER:-$(id -un)}
  eval "$("$ROOT/scripts/slurm_local.sh" env)"
  measure_one "snakemake --cores 1" --cores 1
  if "$ROOT/scripts/slurm_local.sh" status > /dev/null 2>&1; then
    measure_one "profile slurm, --jobs 1" --profile "$ROOT/scripts/snakemake/slurm" --jobs 1
    CI=true measure_one "profile slurm, --jobs 1, CI=true" --profile "$ROOT/scripts/snakemake/slurm" --jobs 1
    measure_one "profile slurm-executor, --jobs 1" --profile "$ROOT/scripts/snakemake/slurm-executor" --jobs 1
  else
    echo "(no local Slurm running: scripts/slurm_local.sh start)"
  fi
}

mkdir -p "$WORK"
echo "work dir: $WORK"
case $MODE in
  local) test_local ;;
  slurm) test_slurm ;;
  measure) test_measure ;;
  *) echo "usage: $0 local|slurm|measure [WORKDIR]" >&2; exit 2 ;;
esac
if (( FAILS )); then echo "$FAILS check(s) failed"; exit 1; fi
echo "all checks passed"
