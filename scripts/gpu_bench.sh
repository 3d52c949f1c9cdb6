#!/usr/bin/env bash
# Every gridrt benchmark on a lent NVIDIA machine, which cannot reach the network: the binaries
# are built here and travel with the shared scenes and the Vulkan loader (BENCHMARKS.md, "GPU
# runs").
#
#   scripts/gpu_bench.sh prepare [DIR]
#       Here: builds the bench binaries (`cargo bench --no-run`), the primitives and shader test
#       binaries and `gridrt`, finding their paths in cargo's JSON messages; strips and packs
#       them with assets/, the shared scenes the benches read (GRIDRT_SCENES, else
#       ../shared/scenes or /work/shared/scenes) and the Vulkan/EGL loader packages
#       (apt-get download) into DIR (default: .gpu_bench in the repository root, ignored by
#       .gitignore), with this script as DIR/gpu_bench.sh.
#   DIR/gpu_bench.sh run
#       There, from the root of the checkout that carries DIR (device tool: carry [".gpu_bench"],
#       command `bash .gpu_bench/gpu_bench.sh run`): installs the loaders if none is
#       installed, then runs `gridrt info --json`, every bench with settings that finish in a few
#       minutes on a GPU, and the primitives tests (the subgroup scans run there), each under a
#       timeout. Writes at most 8 files, each headed with the adapter's name, to $OUT (the
#       device tool's folder), else DIR/results.
#
# GPU_BENCH_ONLY=primitives,primary limits the benches run; GPU_BENCH_TIMEOUT (seconds, default
# 100) bounds each one.
set -euo pipefail

benches=(primitives primary frame uniform lbvh exporter)
tests=(primitives shaders)

# The executable of the last `kind` target cargo built for `cargo ARGS...`.
artifact() {
    local kind=$1
    shift
    cargo "$@" --message-format=json-render-diagnostics |
        jq -r --arg kind "$kind" 'select(.reason == "compiler-artifact" and .executable != null
            and (.target.kind | any(. == $kind))) | .executable' | tail -n 1
}

prepare() {
    local root dest
    root=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
    dest=${1:-$root/.gpu_bench}
    mkdir -p "$dest"
    dest=$(cd "$dest" && pwd)
    cd "$root"
    local stage
    stage=$(mktemp -d)
    trap 'rm -rf "$stage"' RETURN
    mkdir -p "$stage/bin"
    # Executables from cargo's JSON messages (diagnostics still go to the terminal); an empty
    # path (a failed build) stops below.
    local executables=()
    local bench test
    for bench in "${benches[@]}"; do
        executables+=("$(artifact bench bench --no-run --bench "$bench")")
    done
    for test in "${tests[@]}"; do
        executables+=("$(artifact test test --release --no-run --test "$test")")
    done
    local gridrt
    gridrt=$(artifact bin build --release --bin gridrt)
    local names=("${benches[@]/#/bench-}" "${tests[@]/#/test-}")
    local i
    for i in "${!names[@]}"; do
        [[ -x ${executables[$i]} ]] || { echo "no executable for ${names[$i]}" >&2; exit 1; }
        cp "${executables[$i]}" "$stage/bin/${names[$i]}"
    done
    cp "$gridrt" "$stage/bin/gridrt"
    strip "$stage"/bin/*
    tar -C "$stage" -czf "$dest/bin.tar.gz" bin
    tar -czf "$dest/assets.tar.gz" assets

    local scenes=${GRIDRT_SCENES:-}
    if [[ -z $scenes ]]; then
        for scenes in ../shared/scenes /work/shared/scenes ""; do
            [[ -z $scenes || -d $scenes ]] && break
        done
    fi
    if [[ -n $scenes && -d $scenes ]]; then
        tar -C "$scenes" -czf "$dest/scenes.tar.gz" bunny dragon sibenik
    else
        echo "no shared scenes found: the benches will skip them" >&2
        rm -f "$dest/scenes.tar.gz"
    fi

    # The loaders, as the device notes say (a bare machine may lack libvulkan1).
    mkdir -p "$dest/debs" /tmp/gpu_bench_apt/partial
    local apt=(-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=/tmp/gpu_bench_apt)
    if apt-get "${apt[@]}" update >/dev/null 2>&1; then
        (cd "$dest/debs" && apt-get "${apt[@]}" download libvulkan1 libegl1 libglvnd0 >/dev/null) ||
            echo "apt-get download failed: the device must have its own Vulkan loader" >&2
    else
        echo "apt-get update failed: the device must have its own Vulkan loader" >&2
    fi

    {
        echo "manifest_dir=$root"
        echo "commit=$(git rev-parse --short HEAD)$(git diff --quiet HEAD || echo -dirty)"
        echo "prepared=$(date -u +%Y-%m-%dT%H:%MZ)"
    } >"$dest/manifest"
    cp "$root/scripts/gpu_bench.sh" "$dest/gpu_bench.sh"
    du -sh "$dest"
    echo "device tool: carry [\"${dest#"$root"/}\"], command: bash ${dest#"$root"/}/gpu_bench.sh run"
}

run() {
    local bundle out work
    bundle=$(cd "$(dirname "$0")" && pwd)
    out=${OUT:-$bundle/results}
    mkdir -p "$out"
    work=$(mktemp -d)
    # shellcheck disable=SC1091
    source "$bundle/manifest"
    tar -C "$work" -xzf "$bundle/bin.tar.gz"
    mkdir -p "$work/root" "$work/scenes"
    tar -C "$work/root" -xzf "$bundle/assets.tar.gz"
    [[ -f $bundle/scenes.tar.gz ]] && tar -C "$work/scenes" -xzf "$bundle/scenes.tar.gz"

    if ! ldconfig -p | grep -q libvulkan.so.1; then
        for deb in "$bundle"/debs/*.deb; do
            [[ -f $deb ]] && dpkg -x "$deb" /
        done
        ldconfig
    fi
    local icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
    if [[ -f $icd ]] && ! ls /usr/share/vulkan/icd.d/*nvidia* /etc/vulkan/icd.d/*nvidia* >/dev/null 2>&1; then
        export VK_DRIVER_FILES=$icd
        export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
    fi
    # The binaries find assets/ (and the uniform bench its scenes) under the folder they were
    # built in: recreate it here when this machine lacks it.
    if [[ ! -e $manifest_dir ]]; then
        mkdir -p "$(dirname "$manifest_dir")"
        ln -s "$work/root" "$manifest_dir"
    fi
    if [[ ! -e $manifest_dir/../shared/scenes ]]; then
        mkdir -p "$manifest_dir/../shared"
        ln -s "$work/scenes" "$manifest_dir/../shared/scenes"
    fi
    export GRIDRT_SCENES=$work/scenes XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/xdg}
    mkdir -p "$XDG_RUNTIME_DIR"
    export WGPU_BACKEND=${WGPU_BACKEND:-vulkan}

    # Built against this machine's glibc (Debian 12's 2.36; the binaries ask for 2.35): say so
    # plainly where the device's is older.
    if ! "$work/bin/gridrt" --version >/dev/null 2>"$out/info.json"; then
        { echo "gridrt does not start here:"; ldd --version | head -n 1; ldd "$work/bin/gridrt"; } \
            >>"$out/info.json" 2>&1
        cat "$out/info.json" >&2
        exit 1
    fi
    "$work/bin/gridrt" info --json >"$out/info.json" || true
    local adapter
    adapter=$("$work/bin/gridrt" info 2>&1 | sed -n 's/^adapter: //p' | head -n 1)
    echo "adapter: ${adapter:-none found}"
    if [[ -z $adapter || $adapter == *llvmpipe* ]]; then
        echo "warning: no GPU adapter (${adapter:-none}); the numbers are not a GPU's" >&2
    fi
    local limit=${GPU_BENCH_TIMEOUT:-100}
    local only=${GPU_BENCH_ONLY:-$(IFS=,; echo "${benches[*]}")}
    header() {
        echo "# $1 on $adapter"
        echo "# $(date -u +%Y-%m-%dT%H:%MZ), gridrt $commit (prepared $prepared), $(uname -n)"
        nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>/dev/null |
            sed 's/^/# nvidia-smi: /' || true
    }
    local bench settings
    for bench in "${benches[@]}"; do
        [[ ,$only, == *,$bench,* ]] || continue
        case $bench in
        primitives) settings="GRIDRT_BENCH_SIZES=1048576,4194304,16777216 GRIDRT_BENCH_SORT_ITEMS=64,256,1024,4096" ;;
        primary) settings="GRIDRT_BENCH_SIZES=256,1024" ;;
        frame) settings="GRIDRT_BENCH_SIZES=1024" ;;
        uniform) settings="" ;;
        lbvh) settings="GRIDRT_BENCH_SIZE=1024 GRIDRT_BENCH_SAMPLES=5" ;;
        exporter) settings="GRIDRT_BENCH_SIZE=512 GRIDRT_BENCH_FRAMES=24" ;;
        esac
        echo "== $bench ($settings)"
        {
            header "bench $bench"
            echo "# settings: $settings; criterion --measurement-time 1 where the bench uses it"
            # Criterion benches take its flags; the others ignore their arguments.
            (cd "$work" && env $settings timeout "$limit" "$work/bin/bench-$bench" --bench \
                --measurement-time 1 2>&1) || echo "# exit status $? (124: past the ${limit} s timeout)"
        } >"$out/$bench.txt"
        tail -n 30 "$out/$bench.txt"
    done
    {
        for test in "${tests[@]}"; do
            header "tests/$test.rs"
            (cd "$work" && timeout "$limit" "$work/bin/test-$test" 2>&1) ||
                echo "# exit status $? (124: past the ${limit} s timeout)"
        done
    } >"$out/tests.txt"
    grep -E "^test result|FAILED|panicked" "$out/tests.txt" || true
    echo "results in $out"
}

case ${1:-} in
prepare) shift; prepare "$@" ;;
run) run ;;
*)
    echo "usage: $0 prepare [DIR] | $0 run" >&2
    exit 2
    ;;
esac
