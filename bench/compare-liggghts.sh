#!/usr/bin/env bash
# Runs `segforce bench` and LIGGGHTS 3.8 on the same problem (the study's sheared bed:
# the same particles, walls, contact law, forcing and skin, written out by segforce) on 1
# and 2 cores, for about 7,000 and 27,000 particles, and prints particle-steps per second,
# peak memory and the ratio. Last line: `speedup: X.XX`, segforce over LIGGGHTS on two
# cores (two threads against two MPI ranks) for the larger bed.
#
# Usage: bench/compare-liggghts.sh [STEPS]   (default 2000 timed steps per run)
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-2000}
warmup=200
work=target/bench-liggghts
mkdir -p "$work"

if ! command -v liggghts >/dev/null || ! command -v mpirun >/dev/null || [ ! -x /usr/bin/time ]; then
  echo "installing LIGGGHTS 3.8, Open MPI and GNU time (Debian packages)" >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts openmpi-bin time >/dev/null
fi
cargo build --release -q -p segforce
segforce=target/release/segforce

# Prepared once (lid at P0, then sheared): not timed.
tile="$work/tile.ckpt"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "problem: sheared bed between rough particle walls, Hertz + tangential history, dt = 1e-5 s, skin 1 mm, $steps steps after $warmup"
printf '%-10s %-8s %-9s %14s %12s %10s\n' code particles cores "steps/s·N" "peak MiB" rebuilds

declare -A rate
for particles in 7000 27000; do
  dir="$work/n$particles"
  mkdir -p "$dir"
  for threads in 1 2; do
    out=$(/usr/bin/time -f '%M' -o "$dir/time.segforce.$threads" \
      "$segforce" bench --json --particles "$particles" --steps "$steps" --warmup-steps "$warmup" \
      --threads "$threads" --tile-cache "$tile" --export-liggghts "$dir")
    n=$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["particles"])')
    r=$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_second"])')
    b=$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["neighbor_rebuilds"])')
    mem=$(awk '{printf "%.1f", $1/1024}' "$dir/time.segforce.$threads")
    rate[segforce,$particles,$threads]=$r
    printf '%-10s %-8s %-9s %14.4e %12s %10s\n' segforce "$n" "$threads" "$r" "$mem" "$b"
  done
  for ranks in 1 2; do
    (cd "$dir" && /usr/bin/time -f '%M' -o time.liggghts.$ranks \
      mpirun --allow-run-as-root --oversubscribe -np "$ranks" liggghts -in in.bench -log log.liggghts.$ranks >/dev/null)
    loop=$(grep -m1 '^Loop time' "$dir/log.liggghts.$ranks")
    r=$(echo "$loop" | awk '{t=$4; s=$9; n=$12; printf "%.6e", n*s/t}')
    builds=$(grep -m1 'Neighbor list builds' "$dir/log.liggghts.$ranks" | awk '{print $NF}')
    mem=$(awk '{printf "%.1f", $1/1024}' "$dir/time.liggghts.$ranks")
    rate[liggghts,$particles,$ranks]=$r
    n=$(echo "$loop" | awk '{print $12}')
    printf '%-10s %-8s %-9s %14.4e %12s %10s\n' liggghts "$n" "$ranks" "$r" "${mem} (per rank)" "$builds"
  done
  for cores in 1 2; do
    python3 -c "print('ratio segforce/LIGGGHTS, $particles particles, $cores core(s): %.2f' % (${rate[segforce,$particles,$cores]}/${rate[liggghts,$particles,$cores]}))"
  done
  python3 -c "print('segforce parallel efficiency, $particles particles, 2 threads: %.0f %%' % (100*${rate[segforce,$particles,2]}/(2*${rate[segforce,$particles,1]})))"
done
python3 -c "print('speedup: %.2f' % (${rate[segforce,27000,2]}/${rate[liggghts,27000,2]}))"
