#!/usr/bin/env bash
# Fuzz the readers for a fixed number of executions each (default 200000), seeded from
# ../shared (copied into temporary corpora, never into the project):
#   loader        the glTF rig loader: every file of ../shared/gltf and ../shared/gltf-invalid
#   urdf          the URDF reader with its meshes: each shared URDF, its mesh references
#                 pointed at mesh.stl / mesh.dae / mesh.obj, followed by shared meshes
#   srdf_package  the SRDF and package.xml readers: each shared URDF with its SRDF and a
#                 package.xml naming the package its mesh URIs use
# Needs a nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
#
#   fuzz/run.sh [RUNS] [TARGET ...]      (every target when none is named)
#
# Prints libFuzzer's summary (executions, coverage) per target; exits non-zero on a crash,
# leaving the reproducer under fuzz/artifacts/TARGET/.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
runs="${1:-200000}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(loader urdf srdf_package)
shared="$here/../../shared"
robots="$shared/urdf"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
sep=$'\n@@IKP-PART@@\n'

# the smallest shared mesh of extension $1 (empty when there is none)
smallest() {
    [ -d "$robots" ] || return 0
    find "$robots" -type f -iname "*.$1" -printf '%s %p\n' | sort -n | head -n 1 | cut -d' ' -f2-
}

# a shared URDF with its mesh references pointed at the fuzz target's files ($2: a prefix)
pointed() {
    sed -E "s#filename=\"[^\"]*\.[sS][tT][lL]\"#filename=\"$2mesh.stl\"#g;
            s#filename=\"[^\"]*\.[dD][aA][eE]\"#filename=\"$2mesh.dae\"#g;
            s#filename=\"[^\"]*\.[oO][bB][jJ]\"#filename=\"$2mesh.obj\"#g" "$1"
}

seed() {
    local target="$1" corpus="$work/$1" n=0
    mkdir -p "$corpus"
    case "$target" in
    loader)
        for d in "$shared/gltf" "$shared/gltf-invalid"; do
            [ -d "$d" ] || continue
            while IFS= read -r -d '' f; do
                n=$((n + 1))
                cp "$f" "$corpus/$n-$(basename "$f")"
            done < <(find "$d" -type f \( -name '*.gltf' -o -name '*.glb' -o -name '*.vrm' \) -size -1024k -print0)
        done
        ;;
    urdf)
        local stl dae obj
        stl="$(smallest stl)" dae="$(smallest dae)" obj="$(smallest obj)"
        [ -d "$robots" ] || return 0
        while IFS= read -r -d '' f; do
            n=$((n + 1))
            {
                pointed "$f" ""
                for m in "$stl" "$dae" "$obj"; do
                    printf '%s' "$sep"
                    [ -z "$m" ] || cat "$m"
                done
            } > "$corpus/$n-$(basename "$f")"
        done < <(find "$robots" -type f -name '*.urdf' -size -1024k -print0)
        ;;
    srdf_package)
        [ -d "$robots" ] || return 0
        while IFS= read -r -d '' f; do
            n=$((n + 1))
            local srdf
            srdf="$(find "$robots" -name "$(basename "${f%.urdf}").srdf" | head -n 1)"
            {
                pointed "$f" "package://fuzzpkg/"
                printf '%s' "$sep"
                [ -z "$srdf" ] || cat "$srdf"
                printf '%s' "$sep"
                printf '<?xml version="1.0"?>\n<package format="3">\n  <name>fuzzpkg</name>\n  <version>1.0.0</version>\n</package>\n'
            } > "$corpus/$n-$(basename "$f")"
        done < <(find "$robots" -type f -name '*.urdf' -size -1024k -print0)
        ;;
    *)
        echo "unknown target '$target' (loader, urdf, srdf_package)" >&2
        exit 2
        ;;
    esac
    echo "$target: seed corpus of $(find "$corpus" -type f | wc -l) files"
}

cd "$here/.."
for t in "${targets[@]}"; do
    seed "$t"
    cargo +nightly fuzz run "$t" "$work/$t" -- -runs="$runs" -max_len=1048576 \
        -rss_limit_mb=4096 -timeout=10 -print_final_stats=1
done
