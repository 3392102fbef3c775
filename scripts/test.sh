#!/usr/bin/env bash
# Every test: formatting, lints, the Rust tests of the whole workspace, the
# Python tests (the FMU with fmpy, the bridge, HIL, the README's quick
# starts, the examples, the Python package) and the manual (built with a
# pinned mdbook, its links checked offline). Works on a fresh machine with the Rust toolchain
# and python3; the venv and mdbook are made here.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/pip install -q --disable-pip-version-check -r requirements-test.txt
export WHEELBOT_PYTHON="$PWD/.venv/bin/python"
# The SocketCAN tests boot a User-Mode Linux kernel with vcan.
scripts/uml-vcan-deps.sh
# The manual's mdbook (once: about 2 minutes; then reused from target/tools).
scripts/mdbook.sh --version

cargo fmt --all --check
cargo clippy --workspace --all-targets -- -D warnings
# The FMU first: the importer's tests and the Python tests load it.
cargo run --release -q -p fmu
# Every binary and library the tests run, the proxy FMU's cdylib included
# (cargo test builds no cdylib), in the selection of `cargo test
# --workspace`, so that Zenoh is compiled once.
cargo build --release -q --workspace --all-targets
cargo test --release --workspace
# The Python package (python/, PyO3 + maturin): built into a wheel and
# installed into the test venv as a user would (`pip install ./python`;
# maturin reuses the workspace's compiled crates), then its tests, which
# also run the examples under examples/python.
.venv/bin/pip install -q --disable-pip-version-check ./python
.venv/bin/python -m pytest -q tests/python
.venv/bin/python -m pytest -q python/tests
echo "all tests passed"
