#!/usr/bin/env bash
# The GPU benchmarks in one go, for a machine with a CUDA GPU (docs/performance.md).
#
#   bash benchmark/gpu_check.sh [OUT]        (default OUT: out/gpu_check)
#
# synth: the paper preset's colour stage and whole frame (tests/benchmarks/test_bench_synth.py),
# once on Mitsuba's cuda_ad_rgb and once on llvm_ad_rgb (MHHI_MITSUBA_VARIANT), printed side by side
# (median s and M samples/s); the GPU test of tests/synth/test_variant.py first.
# Without a GPU (no /dev/nvidiactl, or cuda_ad_rgb does not render) it says so and exits 0.
# MHHI_GPU_CHECK_K narrows the synth benchmarks (a pytest -k expression); the default keeps the
# paper preset's colour stage (today's and every option of OPTIONS) and today's whole frame.
set -uo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=${1:-out/gpu_check}
mkdir -p "$OUT"

if [ ! -e /dev/nvidiactl ] || ! "$PY" -c 'import sys
from mhhi.synth.mitsuba_variant import probe_variant
ok, why = probe_variant("cuda_ad_rgb", timeout=300)
print(why, file=sys.stderr) if not ok else None
sys.exit(0 if ok else 1)'; then
    echo "gpu_check: no CUDA GPU here (no /dev/nvidiactl, or Mitsuba's cuda_ad_rgb does not render): skipped"
    exit 0
fi
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null | sed 's/^/gpu_check: GPU /'

status=0
# synth
"$PY" -m pytest -q -p no:cacheprovider tests/synth/test_variant.py -rs || status=1
K=${MHHI_GPU_CHECK_K:-"paper and (color_all_cameras or whole_frame or color_option)"}
for v in cuda_ad_rgb llvm_ad_rgb; do
    echo "gpu_check: synth benchmarks on $v"
    MHHI_MITSUBA_VARIANT=$v "$PY" -m pytest -q -p no:cacheprovider tests/benchmarks/test_bench_synth.py \
        --benchmark-enable --benchmark-only --benchmark-columns=min,median,max,rounds \
        -k "$K" --benchmark-json="$OUT/synth-$v.json" || status=1
done
"$PY" - "$OUT/synth-cuda_ad_rgb.json" "$OUT/synth-llvm_ad_rgb.json" <<'EOF' | tee "$OUT/synth-side-by-side.md"
import json, sys
rows = {}
for path, variant in zip(sys.argv[1:], ("cuda_ad_rgb", "llvm_ad_rgb")):
    try:
        data = json.load(open(path))
    except OSError:
        continue
    for b in data["benchmarks"]:
        rows.setdefault(b["name"], {})[variant] = b
print("| benchmark | cuda_ad_rgb median s | llvm_ad_rgb median s | llvm / cuda | cuda M samples/s | llvm M samples/s |")
print("|---|---|---|---|---|---|")
for name, by in rows.items():
    c, l = by.get("cuda_ad_rgb"), by.get("llvm_ad_rgb")
    mc = c["stats"]["median"] if c else float("nan")
    ml = l["stats"]["median"] if l else float("nan")
    rc = c["extra_info"].get("Msamples_per_s", "") if c else ""
    rl = l["extra_info"].get("Msamples_per_s", "") if l else ""
    print(f"| {name} | {mc:.3f} | {ml:.3f} | {ml / mc:.1f} | {rc} | {rl} |")
EOF

# tracker: no GPU path yet (the shape prior's 300 sample renders stay on the CPU; docs/performance.md),
# so these are its CPU figures on the GPU machine, to set beside the synth's
"$PY" -m pytest -q -p no:cacheprovider tests/benchmarks/test_bench_tracker.py --benchmark-enable --benchmark-only \
    --benchmark-columns=min,median,max,rounds --benchmark-json="$OUT/tracker.json" || status=1

exit $status
