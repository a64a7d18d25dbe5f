#!/usr/bin/env bash
# Builds the sandbox's web page into a folder of static files (default target/web-page):
# the wasm32 module (cargo, profile `web`), its JavaScript bindings (wasm-bindgen, at the version
# of Cargo.lock's wasm-bindgen crate: the two must match), and the page's own files.
#   bash web/build.sh [OUT_DIR]        then: omnibot serve   (http://127.0.0.1:8000/)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/web-page}"
want=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"$/\1/p')
if ! command -v wasm-bindgen >/dev/null; then
    echo "error: wasm-bindgen is not installed; install the version Cargo.lock uses:" >&2
    echo "  cargo install wasm-bindgen-cli --version $want" >&2
    exit 2
fi
have=$(wasm-bindgen --version | awk '{print $2}')
if [ "$have" != "$want" ]; then
    echo "error: wasm-bindgen $have is installed, Cargo.lock's wasm-bindgen is $want; install that one:" >&2
    echo "  cargo install wasm-bindgen-cli --version $want --force" >&2
    exit 2
fi
if ! rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
    rustup target add wasm32-unknown-unknown
fi
# A target folder of its own: the native builds' flags and artifacts stay as they are.
target_dir="${CARGO_TARGET_DIR:-target}/wasm"
CARGO_TARGET_DIR="$target_dir" cargo build --profile web --target wasm32-unknown-unknown -p omnibot-web
# Written beside the old page, then swapped in: a half-built page is never served.
tmp="$out.partial"
rm -rf "$tmp"
mkdir -p "$tmp"
wasm-bindgen --target web --no-typescript --out-dir "$tmp" \
    "$target_dir/wasm32-unknown-unknown/web/omnibot_web.wasm"
cp web/index.html web/omnibot.js web/omnibot.css "$tmp/"
rm -rf "$out"
mv "$tmp" "$out"
wasm="$out/omnibot_web_bg.wasm"
echo "web page: $out ($(du -k "$wasm" | cut -f1) KiB of wasm, $(gzip -9c "$wasm" | wc -c | awk '{printf "%.0f", $1/1024}') KiB gzipped); serve it with: omnibot serve $out"
