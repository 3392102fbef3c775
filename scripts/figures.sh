#!/usr/bin/env bash
# The figures of the README and the manual (docs/src/figures/), made again
# with the built binaries (cargo build --release --workspace) and, for the
# animation's still, headless Chromium. Run it after a change that moves
# them; the figures are checked in, so the README shows them without a
# build.
set -euo pipefail
cd "$(dirname "$0")/.."
W=target/release/wheelbot
F=docs/src/figures
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
# The main job's run: the paper's vertical jump in the full contact model.
$W -q simulate --reference vertical-jump --plot "$T/vj.png"
cp "$T/vj_jumps.png" "$F/vertical-jump.png"
# The best first jump of the paper's family (designer.md).
$W -q optimize --objective first-apex --family paper --generations 100 --population 24 --seed 2 \
    --figures png --out-dir "$T/best"
cp "$T/best/best_jumps.png" "$F/first-apex-jumps.png"
# The highest apex over friction and pendulum mass.
$W -q sweep --vary mu=0.2:1.0:9 --vary m_p=0.10:0.15:6 --out "$T/sweep.csv" \
    --plot "$F/sweep-mu-m_p.png" --figure max_apex_body_lengths
# The animation at t = 7.8 s.
$W -q simulate --reference vertical-jump --animate "$T/vj.html"
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$T/profile" \
    --window-size=1000,560 --virtual-time-budget=2000 --screenshot="$F/animation.png" \
    "file://$T/vj.html?t=7.8"
ls -la "$F"
