#!/usr/bin/env bash
# The manual's mdbook, pinned: `scripts/mdbook.sh build docs` (any mdbook
# arguments). Installed on first use from crates.io into target/tools/
# (`cargo install --locked`, without the `serve` and `watch` features the
# manual does not need: about 2 minutes on 2 cores), then reused.
#
# Why from crates.io: the project's registries are crates.io, PyPI and
# Debian's; mdbook's prebuilt release binaries are on GitHub, and its PyPI
# wheels are a third party's repackaging. `--path` prints the binary's
# path instead of running it.
set -euo pipefail
cd "$(dirname "$0")/.."
VERSION=0.5.4
ROOT="$PWD/target/tools/mdbook-$VERSION"
BIN="$ROOT/bin/mdbook"
if ! { [ -x "$BIN" ] && "$BIN" --version 2>/dev/null | grep -qx "mdbook v$VERSION"; }; then
    echo "scripts/mdbook.sh: installing mdbook $VERSION into $ROOT (once: about 2 minutes)" >&2
    cargo install --locked --quiet mdbook --version "$VERSION" \
        --no-default-features --features search \
        --root "$ROOT" --target-dir "$PWD/target/tools/build"
    rm -rf "$PWD/target/tools/build"
fi
if [ "${1:-}" = "--path" ]; then
    echo "$BIN"
    exit 0
fi
exec "$BIN" "$@"
