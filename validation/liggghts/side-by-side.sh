#!/usr/bin/env bash
# Validation item 7: segforce and LIGGGHTS 3.8 step one state through the same window.
#  1. segforce runs validation/liggghts/scenario.toml to t = 0.8 s (sheared, before its window);
#  2. `segforce bench --run … --export-liggghts` writes that state, its forcing (lid at P0,
#     stabilizing force, gravity, tethers) and the steps left for LIGGGHTS;
#  3. segforce resumes to its end, LIGGGHTS runs the exported deck on 2 MPI ranks;
#  4. compare.py reads both codes' frames and tether forces and writes
#     validation/liggghts/comparison.json and side-by-side.png, which `segforce validate` reports.
# Usage: validation/liggghts/side-by-side.sh   (about 20 minutes on 2 cores, LIGGGHTS most of it; work in
# target/liggghts-side-by-side, which it makes anew)
set -euo pipefail
cd "$(dirname "$0")/../.."
work=target/liggghts-side-by-side
stop_step=80000

if ! command -v liggghts >/dev/null || ! command -v mpirun >/dev/null; then
  echo "installing LIGGGHTS 3.8 and Open MPI (Debian packages)" >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts openmpi-bin >/dev/null
fi
cargo build --release -q --bin segforce
segforce=target/release/segforce
rm -rf "$work"
mkdir -p "$work"

# A run stopped on request exits with status 3.
status=0
"$segforce" run validation/liggghts/scenario.toml -o "$work/segforce" --threads 1 --stop-at-step "$stop_step" || status=$?
if [ "$status" != 3 ]; then
  echo "the segforce run did not stop at step $stop_step (exit status $status)" >&2
  exit 1
fi
"$segforce" bench --run "$work/segforce" --export-liggghts "$work/liggghts"
"$segforce" run --resume "$work/segforce" --threads 1
(cd "$work/liggghts" && mpirun --allow-run-as-root --oversubscribe -np 2 liggghts -in in.segforce -log log.liggghts >/dev/null)

venv="$work/venv"
python3 -m venv "$venv"
"$venv/bin/pip" install -q numpy matplotlib
"$venv/bin/python" validation/liggghts/compare.py "$work" validation/liggghts
cp "$work/liggghts/in.segforce" "$work/liggghts/export.json" validation/liggghts/
# What the numbers trace back to (the particle frames stay in $work): segforce's summary and
# profiles, LIGGGHTS's log and series.
mkdir -p validation/liggghts/segforce-run validation/liggghts/liggghts-run
cp "$work"/segforce/{summary.json,profiles.csv,profiles.units.csv,scenario.resolved.toml,run_info.json,log.txt} validation/liggghts/segforce-run/
cp "$work"/liggghts/{series.txt,log.liggghts} validation/liggghts/liggghts-run/
echo "wrote validation/liggghts/comparison.json and side-by-side.png, .svg"
