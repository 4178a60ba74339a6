#!/usr/bin/env bash
# Where the simulation kernel's time goes: samples one build of the batch benchmark with perf and
# groups the samples by the kernel's parts (exp, sin/cos, the divisions of eq. 27, plant, RK4,
# mixer, cascade, metrics). Usage:
#   tests/bench/sim_profile.sh [--variant baseline|avx2|avx512] [--build DIR]
# Needs perf (Debian: linux-perf). The kernel is force-inlined into one function per build, so
# the grouping is by source line; it needs a build with line tables, made here in DIR (default
# build-prof: the project's Release flags plus -g, which does not change the generated code).
# Samples are of the cpu-clock software event (virtual machines often expose no hardware
# counters); a sample lands on the instruction that waits, so a line's share includes the
# latency of the results it waits for (the division line includes waiting for the exp).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
variant=avx512 build="$root/build-prof"
while [ $# -gt 0 ]; do
  case "$1" in
    --variant) variant="$2"; shift 2 ;;
    --build) build="$2"; shift 2 ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "unknown argument '$1'; see --help" >&2; exit 2 ;;
  esac
done
case "$variant" in
  baseline) arg=0 ;; avx2) arg=1 ;; avx512) arg=2 ;;
  *) echo "--variant '$variant' is unknown; expected baseline, avx2 or avx512" >&2; exit 2 ;;
esac
command -v perf > /dev/null || { echo "perf is not installed (Debian: apt-get install linux-perf)" >&2; exit 2; }
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS=-g > /dev/null
fi
cmake --build "$build" -j2 --target sim_bench > /dev/null
data="$(mktemp -d)/perf.data"
perf record -q -e cpu-clock -F 4000 -o "$data" -- \
  "$build/bin/sim_bench" --benchmark_filter="BM_BatchBuild/0/16/$arg/" 2>&1 | grep per_candidate
# The report arrives on standard input, so the grouping script is passed with -c.
read -r -d '' group <<'EOF' || true
import collections, re, sys
src = sys.argv[1]

def ranges(fname, marks):
    """(first, last, name) line ranges of the functions whose header matches each pattern."""
    lines = open(src + fname).read().split('\n')
    out = []
    for name, pat in marks:
        for i, l in enumerate(lines, 1):
            if re.search(pat, l):
                j = i
                while j < len(lines) and lines[j - 1] != '}':
                    j += 1
                out.append((i, j, name))
                break
    return out

parts = {
    'detmath.h': ranges('detmath.h', [
        ('exp (ExpN)', r'QS_INLINE void ExpN'), ('sin/cos (SinCosN)', r'QS_INLINE void SinCosN'),
        ('sqrt', r'QS_INLINE T Sqrt'), ('log/pow', r'QS_INLINE T Log\('), ('log/pow', r'QS_INLINE T PowAbs'),
        ('select', r'QS_INLINE T Select'), ('min/max/clamp', r'QS_INLINE T Min'),
        ('min/max/clamp', r'QS_INLINE T Max'), ('min/max/clamp', r'QS_INLINE T Clamp'),
        ('bit operations (abs, copysign, casts, masks)', r'QS_INLINE T Abs'),
        ('bit operations (abs, copysign, casts, masks)', r'QS_INLINE T CopySign'),
        ('bit operations (abs, copysign, casts, masks)', r'QS_INLINE typename Lane<T>::Int Bits'),
        ('bit operations (abs, copysign, casts, masks)', r'QS_INLINE T FromBits'),
        ('bit operations (abs, copysign, casts, masks)', r'QS_INLINE typename Lane<T>::Mask AsMask'),
        ('broadcasts (Splat)', r'QS_INLINE T Splat')]),
    'cascade.h': ranges('cascade.h', [
        ('NLPID (eq. 27) without exp and division', r'QS_INLINE void NlpidN'),
        ('cascade (setpoints, thrust, integrators)', r'QS_INLINE void CascadeStep'),
        ('cascade (setpoints, thrust, integrators)', r'IntegrateChannel\(')]),
    'plant_impl.h': ranges('plant_impl.h', [
        ('plant derivative', r'QS_INLINE void DerivTrig'), ('RK4 combination', r'QS_INLINE void Rk4Trig'),
        ('mixer', r'QS_INLINE void MixLanes')]),
}
division = [i for i, l in enumerate(open(src + 'cascade.h').read().split('\n'), 1) if '/ (1.0 + gain[i])' in l]

def part(f, l):
    if f == 'cascade.h' and l in division:
        return 'division K_j2 / (1 + exp) (eq. 27)'
    for a, b, name in parts.get(f, []):
        if a <= l <= b:
            return name
    if f == 'sim_kernel.h':
        return 'kernel loop (metrics, divergence, noise)'
    return 'other (' + f + ')'

share = collections.Counter()
for line in sys.stdin:
    m = re.match(r'\s*([\d.]+)%\s+(\S+?):(\d+)\s*$', line)
    if m:
        share[part(m.group(2), int(m.group(3)))] += float(m.group(1))
    else:
        m = re.match(r'\s*([\d.]+)%\s+(.*)$', line)
        if m:
            share['other'] += float(m.group(1))
rest = 0.0
for name, v in share.most_common():
    if v < 0.5:
        rest += v
    else:
        print(f'{v:6.1f} %  {name}')
print(f'{rest:6.1f} %  the rest (each below 0.5 %)')
EOF
perf report -i "$data" --no-children --sort srcline --stdio -g none 2>/dev/null | grep -v '^#' |
  python3 -c "$group" "$root/services/quadsim/"
rm -r "$(dirname "$data")"
