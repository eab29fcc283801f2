#!/usr/bin/env bash
# Runs `segforce bench` and LIGGGHTS 3.8 on the same problem (the study's sheared bed:
# the same particles, walls, contact law, forcing and skin, written out by segforce) on 1
# and 2 cores, for about 7,000 and 27,000 particles, and prints particle-steps per second,
# peak memory and the ratio. Every case runs once per round, in the same order, and the
# figures are medians over the rounds: on a shared machine one run of either code can be
# a third slower than the next, so a single round measures the neighbours as much as the
# codes. Last line: `speedup: X.XX`, segforce over LIGGGHTS on two cores (two threads
# against two MPI ranks) for the larger bed, from the medians. Beside each median, the
# figure from each case's fastest round: what the machine lets a code do undisturbed (a
# neighbour on the machine only ever slows a run down).
#
# Usage: bench/compare-liggghts.sh [STEPS] [ROUNDS]   (defaults: 2000 timed steps, 3 rounds)
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-2000}
rounds=${2:-3}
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
# The script's own cache: prepared again by a newer build (segforce never overwrites a file
# that is not a tile of its own version).
if [ -e "$tile" ] && [ "$tile" -ot "$segforce" ]; then rm -f "$tile"; fi
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "problem: sheared bed between rough particle walls, Hertz + tangential history, dt = 1e-5 s, skin 1 mm, $steps steps after $warmup"
echo "rounds: $rounds (each runs every case once; figures below are medians over rounds)"

runs="$work/runs.txt"
: >"$runs"
for round in $(seq 1 "$rounds"); do
  for particles in 7000 27000; do
    dir="$work/n$particles"
    mkdir -p "$dir"
    for threads in 1 2; do
      out=$(/usr/bin/time -f '%M' -o "$dir/time.segforce.$threads" \
        "$segforce" bench --json --particles "$particles" --steps "$steps" --warmup-steps "$warmup" \
        --threads "$threads" --tile-cache "$tile" --export-liggghts "$dir")
      echo "$out" | python3 -c '
import json, sys
d = json.load(sys.stdin)
kib = int(open(sys.argv[1]).read().split()[-1])
print("segforce", sys.argv[2], sys.argv[3], d["particles"], d["particle_steps_per_second"], kib, d["neighbor_rebuilds"])
' "$dir/time.segforce.$threads" "$round" "$threads" >>"$runs"
    done
    for ranks in 1 2; do
      (cd "$dir" && /usr/bin/time -f '%M' -o time.liggghts.$ranks \
        mpirun --allow-run-as-root --oversubscribe -np "$ranks" liggghts -in in.bench -log log.liggghts.$ranks >/dev/null)
      loop=$(grep -m1 '^Loop time' "$dir/log.liggghts.$ranks")
      r=$(echo "$loop" | awk '{t=$4; s=$9; n=$12; printf "%.6e", n*s/t}')
      n=$(echo "$loop" | awk '{print $12}')
      builds=$(grep -m1 'Neighbor list builds' "$dir/log.liggghts.$ranks" | awk '{print $NF}')
      kib=$(tail -1 "$dir/time.liggghts.$ranks")
      echo "liggghts $round $ranks $n $r $kib $builds" >>"$runs"
    done
  done
  echo "round $round of $rounds done" >&2
done

python3 - "$runs" <<'PY'
import statistics, sys
from collections import defaultdict

rate, meta = defaultdict(dict), {}
for line in open(sys.argv[1]):
    code, rnd, cores, n, r, kib, builds = line.split()
    key = (code, int(n), int(cores))
    rate[key][int(rnd)] = float(r)
    meta[key] = (float(kib) / 1024, builds)

def median(key):
    return statistics.median(rate[key].values())

def best(key):
    return max(rate[key].values())

print("%-10s %-8s %-6s %22s %12s %24s %20s %9s" % ("code", "particles", "cores",
      "steps/s·N (median)", "(best)", "(each round)", "peak MiB", "rebuilds"))
for key in sorted(rate, key=lambda k: (k[1], k[0] != "segforce", k[2])):
    code, n, cores = key
    each = " ".join("%.2e" % rate[key][r] for r in sorted(rate[key]))
    mib, builds = meta[key]
    peak = "%.1f" % mib + (" (per rank)" if code == "liggghts" else "")
    print("%-10s %-8d %-6d %22.4e %12.4e %24s %20s %9s" % (code, n, cores, median(key), best(key), each, peak, builds))

# Both codes read the same data file, so they count the same particles.
sizes = sorted({k[1] for k in rate if k[0] == "segforce"})
def rounds(key):
    return sorted(rate[key])
for n, label in zip(sizes, ["7000", "27000"]):
    for cores in (1, 2):
        s, l = ("segforce", n, cores), ("liggghts", n, cores)
        each = ", ".join("%.2f" % (rate[s][r] / rate[l][r]) for r in rounds(s))
        print("ratio segforce/LIGGGHTS, %s particles, %d core(s): %.2f (rounds: %s; best rounds: %.2f)"
              % (label, cores, median(s) / median(l), each, best(s) / best(l)))
    for code in ("segforce", "liggghts"):
        one, two = (code, n, 1), (code, n, 2)
        each = ", ".join("%.0f" % (100 * rate[two][r] / (2 * rate[one][r])) for r in rounds(one))
        what = "2 threads" if code == "segforce" else "2 ranks"
        print("%s parallel efficiency, %s particles, %s: %.0f %% (rounds: %s %%; best rounds: %.0f %%)"
              % (code, label, what, 100 * median(two) / (2 * median(one)), each,
                 100 * best(two) / (2 * best(one))))
big = sizes[-1]
print("speedup: %.2f" % (median(("segforce", big, 2)) / median(("liggghts", big, 2))))
PY
