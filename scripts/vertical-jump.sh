#!/usr/bin/env bash
# The main job: build WheelPendulum.fmu and simulate the paper's vertical
# jump, writing out/vertical_jump.{csv,svg,json}.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p out
cargo run --release -q -p fmu
cargo run --release -q -- simulate --reference vertical-jump \
    --out out/vertical_jump.csv --plot out/vertical_jump.svg \
    --summary-json out/vertical_jump.json
echo "FMU:     target/fmu/WheelPendulum.fmu"
echo "CSV:     out/vertical_jump.csv"
echo "plot:    out/vertical_jump.svg"
echo "summary: out/vertical_jump.json"
cat out/vertical_jump.json
