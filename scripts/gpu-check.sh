#!/usr/bin/env bash
# The GPU check: on a machine with a GPU (or a software adapter), list the adapters, hold the
# GPU sweep to the CPU reference on random sizings, and bench the sweep on UDDS and on
# UDDS+HWFET, writing the JSON of each into one folder with a summary. Under 8 minutes on a
# workstation GPU at the default sizes.
#
#   scripts/gpu-check.sh [OUT_DIR]            (default OUT_DIR: gpu-check)
#
# Environment:
#   HEVX_BIN                 the hevx binary (default target/release/hevx, built if missing)
#   HEVX_CHECK_VALIDATE      sizings `hevx validate` compares (default 500)
#   HEVX_CHECK_BENCH         sizings each bench evaluates (default 4096)
#   WGPU_ADAPTER_NAME, WGPU_BACKEND   which adapter (see `hevx adapters`)
#
# Exit status: 0 when every step ran and parity held (99th percentile of the relative fuel
# difference ≤ 0.05 %, largest ≤ 2 %, no verdict apart, every GPU final SOC within the
# tolerance); 1 when parity failed; 2 when a step could not run.
set -uo pipefail

out=${1:-gpu-check}
bin=${HEVX_BIN:-target/release/hevx}
n_validate=${HEVX_CHECK_VALIDATE:-500}
n_bench=${HEVX_CHECK_BENCH:-4096}

for v in "$n_validate" "$n_bench"; do
    case $v in
        '' | *[!0-9]*)
            echo "gpu-check: HEVX_CHECK_VALIDATE and HEVX_CHECK_BENCH must be counts, not \`$v\`" >&2
            exit 2
            ;;
    esac
done
if [ ! -x "$bin" ]; then
    echo "gpu-check: building $bin" >&2
    cargo build --release --locked || exit 2
fi
# The Vulkan loader wants a runtime folder; a headless machine may have none.
if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "$XDG_RUNTIME_DIR" ]; then
    XDG_RUNTIME_DIR=$(mktemp -d)
    export XDG_RUNTIME_DIR
fi
mkdir -p "$out" || exit 2

step() {
    local name=$1
    shift
    local t0=$SECONDS
    if "$@" >"$out/$name.json" 2>"$out/$name.stderr"; then
        echo "gpu-check: $name done in $((SECONDS - t0)) s" >&2
    else
        echo "gpu-check: $name failed (exit $?); see $out/$name.stderr" >&2
        cat "$out/$name.stderr" >&2
        exit 2
    fi
}

"$bin" --version >"$out/version.txt" || exit 2
step adapters "$bin" adapters --json
# `hevx validate` exits 1 when parity fails, having written its report: that is a verdict,
# not a step that could not run.
t0=$SECONDS
"$bin" validate --designs "$n_validate" --cycles udds,hwfet,nycc --json \
    >"$out/validate.json" 2>"$out/validate.stderr"
rc=$?
case $rc in
    0 | 1) echo "gpu-check: validate done in $((SECONDS - t0)) s" >&2 ;;
    *)
        echo "gpu-check: validate failed (exit $rc); see $out/validate.stderr" >&2
        cat "$out/validate.stderr" >&2
        exit 2
        ;;
esac
step bench-udds "$bin" bench --backend gpu --designs "$n_bench" --cycles udds --json
step bench-udds-hwfet "$bin" bench --backend gpu --designs "$n_bench" --cycles udds,hwfet --json

python3 - "$out" <<'EOF'
import json, sys, pathlib
out = pathlib.Path(sys.argv[1])
load = lambda name: json.loads((out / f"{name}.json").read_text())
v = load("validate")
r = v["report"]
lines = [
    f"hevx {(out / 'version.txt').read_text().strip()}",
    f"adapter: {v['adapter']}",
    f"validate: {v['designs']} sizings x {len(v['cycles'])} cycles, {r['compared']} pairs compared; "
    f"fuel max {100 * r['fuel_rel_max']:.4f} %, p99 {100 * r['fuel_rel_p99']:.4f} %; "
    f"verdicts apart {r['feasibility_disagreements']}; GPU SOC beyond tolerance {r['gpu_soc_out_of_tolerance']}; "
    f"GPU {v['gpu_s']:.1f} s, CPU {v['cpu_s']:.1f} s",
]
for name in ["bench-udds", "bench-udds-hwfet"]:
    b = load(name)
    g = b.get("gpu") or {}
    lines.append(
        f"{name}: {b['designs']} sizings on {','.join(b['cycles'])}: {b['designs_per_s']:.1f} designs/s "
        f"({b['wall_s']:.1f} s), march workgroup {b.get('gpu_march_workgroup')}, pool {g.get('pool')} designs, "
        f"{g.get('probes_marched')} probes marched in {g.get('rounds')} rounds"
    )
ok = v["parity_holds"]
lines.append("parity: " + ("held" if ok else "FAILED"))
text = "\n".join(lines) + "\n"
(out / "summary.txt").write_text(text)
print(text, end="")
sys.exit(0 if ok else 1)
EOF
