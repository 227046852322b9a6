#!/usr/bin/env bash
# CLI contract: exit 0 on success, 1 on bad input (with a one-line message naming the problem), --help and
# --version everywhere. Usage: test_cli.sh <path-to-rivermetry> <tmpdir>
set -u
bin=$1; tmp=$2; fail=0
mkdir -p "$tmp"
expect() {  # expect <code> <pattern> <args...>
  local code=$1 pat=$2; shift 2
  out=$("$bin" "$@" 2>&1); rc=$?
  if [ "$rc" -ne "$code" ] || ! grep -qE -- "$pat" <<<"$out"; then
    echo "FAIL: rivermetry $* -> rc=$rc (want $code), output: $out"; fail=1
  else
    echo "ok: rivermetry $* -> $rc"
  fi
}
expect 0 "rivermetry [0-9]" --version
expect 0 "Subcommands" --help
expect 1 "unknown subcommand 'frobnicate'" frobnicate
for sub in $("$bin" --help | awk '/^Subcommands:/{f=1;next} f && NF {print $1}'); do
  expect 0 "Usage|usage" "$sub" --help
done
printf 'ply\nformat binary_little_endian 1.0\nelement vertex 200000000\nproperty float x\nproperty float y\nproperty float z\nend_header\nabc' > "$tmp/lie.ply"
expect 1 "lie.ply: header declares" inspect "$tmp/lie.ply"
printf 'ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n' > "$tmp/trunc.ply"
expect 1 "trunc.ply" inspect "$tmp/trunc.ply"
printf 'ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\nnan 2 3\n' > "$tmp/nan.ply"
expect 1 "non-finite" inspect "$tmp/nan.ply"
printf 'id,X,Y\nA,1,2\n' > "$tmp/gcp_missing.csv"
expect 1 "missing column 'Z'" inspect "$tmp/gcp_missing.csv"
printf 'id,X,Y,Z\nA,1,x2,3\n' > "$tmp/gcp_text.csv"
expect 1 "column 'Y'.*'x2' is not a number" inspect "$tmp/gcp_text.csv"
printf 'principal_distance_mm: [1]\nsensor_width_mm: 6\nsensor_height_mm: 4\nwidth_px: 600\nheight_px: 400\n' > "$tmp/io.yaml"
expect 1 "principal_distance_mm.*wrong type" inspect "$tmp/io.yaml"
expect 1 "no such file" inspect "$tmp/does_not_exist.ply"
printf 'id,X,Y,Z\nA,1,2,3\n' > "$tmp/ok.csv"
expect 0 "1 GCPs" inspect "$tmp/ok.csv"
expect 1 "board-model: bent not in" calibrate --video "$tmp/none.mkv" --board-model bent --out "$tmp/cal"
expect 1 "8x6 is symmetric" calibrate --video "$tmp/none.mkv" --pattern 8x6 --board-model deformable --out "$tmp/cal"
expect 1 "none.mkv" calibrate --video "$tmp/none.mkv" --out "$tmp/cal"
video="$(cd "$(dirname "$0")/.." && pwd)/../shared/data/calibration/camera_calib_720p.mkv"
if [ -f "$video" ]; then
  expect 0 "board \(deformable model\): RMS flat 0\.[0-9]+ px, deformable 0\.2" calibrate --video "$video" \
    --pattern 9x6 --square-size-m 0.025 --board-model deformable --out "$tmp/cal"
  [ -f "$tmp/cal/camera.yaml" ] && grep -q '"board_model": "deformable"' "$tmp/cal/calibration_report.json" \
    || { echo "FAIL: calibrate outputs missing"; fail=1; }
else
  echo "skip: calibrate on the real video ($video not present)"
fi
# One run per output folder: a run whose output folder is locked by another (here the flock tool, as a running
# `rivermetry run` would hold it) is refused, names the folder and the holder's pid, and leaves the pid there.
if command -v flock >/dev/null; then
  proj="$tmp/locked_project"
  mkdir -p "$proj/photos" "$proj/out"
  for f in gcps.csv gcp_observations.csv sections.csv video.mp4 camera.yaml video_gcps.csv; do : > "$proj/$f"; done
  cat > "$proj/project.yaml" <<'YAML'
project: {name: locked, crs: EPSG:32633, output_dir: out}
inputs:
  photos: photos
  gcps: gcps.csv
  gcp_observations: gcp_observations.csv
  water_level_m: 10.0
  sections: sections.csv
  videos: [{name: v, file: video.mp4, camera: camera.yaml, gcp_observations: video_gcps.csv}]
YAML
  echo 4242 > "$proj/out/.rivermetry.lock"
  out=$(flock "$proj/out/.rivermetry.lock" "$bin" run "$proj/project.yaml" 2>&1); rc=$?
  if [ "$rc" -ne 2 ] || ! grep -qE -- "output folder .*locked_project/out is in use by another rivermetry run \(pid 4242" <<<"$out" \
     || [ "$(cat "$proj/out/.rivermetry.lock")" != 4242 ]; then
    echo "FAIL: run on a locked output folder -> rc=$rc (want 2), output: $out"; fail=1
  else
    echo "ok: run on a locked output folder -> $rc"
  fi
else
  echo "skip: run on a locked output folder (no flock tool)"
fi
exit $fail
