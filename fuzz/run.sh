#!/usr/bin/env bash
# Fuzz the rig loader for a fixed number of executions (default 200000), seeded with every file
# of ../shared/gltf and ../shared/gltf-invalid (copied into a temporary corpus, never into the
# project). Needs a nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
#
#   fuzz/run.sh [RUNS]
#
# Prints libFuzzer's summary (executions, coverage); exits non-zero on a crash, leaving the
# reproducer under fuzz/artifacts/loader/.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
runs="${1:-200000}"
shared="$here/../../shared"
corpus="$(mktemp -d)"
trap 'rm -rf "$corpus"' EXIT
n=0
for d in "$shared/gltf" "$shared/gltf-invalid"; do
    [ -d "$d" ] || continue
    while IFS= read -r -d '' f; do
        n=$((n + 1))
        cp "$f" "$corpus/$n-$(basename "$f")"
    done < <(find "$d" -type f \( -name '*.gltf' -o -name '*.glb' -o -name '*.vrm' \) -size -1024k -print0)
done
echo "seed corpus: $(ls "$corpus" | wc -l) files"
cd "$here/.."
cargo +nightly fuzz run loader "$corpus" -- -runs="$runs" -max_len=1048576 -rss_limit_mb=4096 -timeout=10 -print_final_stats=1
