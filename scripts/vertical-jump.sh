#!/usr/bin/env bash
# The main job: build WheelPendulum.fmu and simulate the paper's vertical
# jump twice: in the paper's model (no slip; the run ends at the first
# landing) and in the full contact model (slip, impacts, repeated jumps)
# to 8 s. Each writes a CSV, a plot (and a plot zoomed on the jumps) and
# a summary; the list of flights goes to the terminal.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p out
cargo run --release -q -p fmu
run() { # name, extra options...
    local name=$1
    shift
    echo "== $name"
    cargo run --release -q -- simulate --reference vertical-jump "$@" \
        --out "out/$name.csv" --plot "out/$name.svg" \
        --summary-json "out/$name.json"
}
run vertical_jump_paper --set contact_model=0
run vertical_jump --t-end 8
echo
echo "FMU:     target/fmu/WheelPendulum.fmu"
for name in vertical_jump_paper vertical_jump; do
    echo "$name: out/$name.csv, out/$name.svg, out/${name}_jumps.svg, out/$name.json"
done
