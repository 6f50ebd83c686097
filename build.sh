#!/usr/bin/env bash
# dreamuv: one entry point to build, test, serve and benchmark. `./build.sh help` lists the commands.
#
# Paths are relative to this file's directory. Environment:
#   CARGO_TARGET_DIR          native build directory (default: ./target)
#   DREAMUV_WASM_TARGET_DIR   wasm build directory (default: $CARGO_TARGET_DIR/wasm)
#   DREAMUV_WASM_TOOLCHAIN    auto (default) | rustup | debian: how to get a wasm32 standard library
#   DREAMUV_WASM_OPT          0 to skip wasm-opt (else npm's binaryen, installed once into $CARGO_TARGET_DIR/tools)
#   WASM_OPT_BIN              a wasm-opt to use instead of npm's binaryen
#   CHROMIUM                  the browser the page tests drive (default: /usr/bin/chromium, apt's chromium)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$ROOT"

TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
export CARGO_TARGET_DIR="$TARGET_DIR"
WASM_TARGET_BASE="${DREAMUV_WASM_TARGET_DIR:-$TARGET_DIR/wasm}"
WASM_TOOLCHAIN="${DREAMUV_WASM_TOOLCHAIN:-auto}"
WASM_TRIPLE=wasm32-unknown-unknown
WASM_PROFILE=wasm # [profile.wasm] in Cargo.toml: release + fat LTO, one codegen unit, panic = abort
PKG_DIR="$ROOT/www/pkg"
# getrandom's JS backend (needed once rand is in the tree) and wasm SIMD (the matrix kernel uses it).
WASM_RUSTFLAGS='--cfg getrandom_backend="wasm_js" -C target-feature=+simd128'
# The engines also lower LLVM's inlining and unrolling thresholds from opt-level 3's (225, 300) to 80 and 100:
# the lean engine 946 -> 901 KiB (427 -> 416 KiB gzip), the engine 1,525 -> 1,420 KiB, their unwraps as fast in
# Node (temple and fixtures, lscm+rectify and model+rectify), where opt-level "s" made them 1.2-1.6x slower.
# (Not the viewer: its size-first packages would inline more.)
WASM_ENGINE_RUSTFLAGS="$WASM_RUSTFLAGS -C llvm-args=-inline-threshold=80 -C llvm-args=-unroll-threshold=100"
# Debian 12 (security suite) ships Rust with the standard library's source: enough to build std for wasm32.
DEBIAN_WASM_PACKAGES=(rustc-web cargo-web rust-web-src rust-web-llvm lld-22)

CARGO_BIN_DIR="${CARGO_HOME:-$HOME/.cargo}/bin"
case ":$PATH:" in *":$CARGO_BIN_DIR:"*) ;; *) [ -d "$CARGO_BIN_DIR" ] && PATH="$CARGO_BIN_DIR:$PATH" ;; esac
export PATH

# ---------------------------------------------------------------------------------------------- output

if [ -t 1 ]; then BOLD=$'\033[1m' RED=$'\033[31m' GREEN=$'\033[32m' YELLOW=$'\033[33m' OFF=$'\033[0m'
else BOLD='' RED='' GREEN='' YELLOW='' OFF=''; fi
say() { printf '%s==> %s%s\n' "$BOLD" "$*" "$OFF"; }
warn() { printf '%swarning: %s%s\n' "$YELLOW" "$*" "$OFF" >&2; }
die() { printf '%serror: %s%s\n' "$RED" "$*" "$OFF" >&2; exit 1; }
# Print a command, then run it.
run() { printf '%s$ %s%s\n' "$BOLD" "$*" "$OFF"; "$@"; }
have() { command -v "$1" >/dev/null 2>&1; }
is_root() { [ "$(id -u)" -eq 0 ]; }
now() { date +%s; }

# ---------------------------------------------------------------------------------------- prerequisites

APT_UPDATED=0
# Install Debian packages when we may (root with apt), else stop and say what to install.
apt_install() {
    if ! is_root || ! have apt-get; then
        die "missing packages: $*
  install them with:  sudo apt-get update && sudo apt-get install -y $*"
    fi
    if [ "$APT_UPDATED" = 0 ]; then
        DEBIAN_FRONTEND=noninteractive run apt-get update -q
        APT_UPDATED=1
    fi
    DEBIAN_FRONTEND=noninteractive run apt-get install -y -q "$@"
}

ensure_cargo() {
    if ! have cargo; then
        # No rustup: Debian's Rust 1.96 builds the native side too.
        say "cargo not found: using Debian's Rust (${DEBIAN_WASM_PACKAGES[*]})"
        apt_install "${DEBIAN_WASM_PACKAGES[@]}"
    fi
    have cc || apt_install gcc libc6-dev
}

debian_wasm_ready() {
    [ -x /usr/bin/cargo ] && [ -x /usr/bin/rustc ] && [ -e /usr/bin/rust-lld ] &&
        [ -f /usr/lib/rustlib/src/rust/library/Cargo.lock ]
}

WASM_MODE=''
# Pick how to build for wasm32, installing what is missing: rustup's prebuilt wasm32 standard library where
# rustup can add it, else Debian's rustc-web, which builds std from source (-Z build-std).
select_wasm_toolchain() {
    [ -n "$WASM_MODE" ] && return
    case "$WASM_TOOLCHAIN" in auto | rustup | debian) ;; *) die "DREAMUV_WASM_TOOLCHAIN must be auto, rustup or debian" ;; esac
    local marker="$WASM_TARGET_BASE/.rustup-wasm32-unavailable"
    if [ "$WASM_TOOLCHAIN" != debian ] && have rustup; then
        if rustup target list --installed 2>/dev/null | grep -qx "$WASM_TRIPLE"; then
            WASM_MODE=rustup
        elif [ "$WASM_TOOLCHAIN" = rustup ] || [ ! -e "$marker" ]; then
            say "adding the $WASM_TRIPLE target to the rustup toolchain"
            if run timeout 300 rustup target add "$WASM_TRIPLE"; then
                WASM_MODE=rustup
            else
                warn "rustup cannot add $WASM_TRIPLE here; falling back to Debian's rustc-web (delete $marker to retry rustup)"
                mkdir -p "$WASM_TARGET_BASE" && : >"$marker"
            fi
        fi
    fi
    if [ -z "$WASM_MODE" ]; then
        [ "$WASM_TOOLCHAIN" = rustup ] && die "rustup has no $WASM_TRIPLE target (DREAMUV_WASM_TOOLCHAIN=rustup)"
        if ! debian_wasm_ready; then
            say "no wasm32 standard library from rustup: installing Debian's Rust with its std source"
            apt_install "${DEBIAN_WASM_PACKAGES[@]}"
            debian_wasm_ready || die "Debian's rustc-web is installed but /usr/bin/rust-lld or the std source is missing"
        fi
        WASM_MODE=debian
    fi
    if [ "$WASM_MODE" = debian ]; then
        say "wasm32 toolchain: Debian's $(/usr/bin/rustc --version) with -Z build-std"
    else
        say "wasm32 toolchain: rustup's $(rustc --version) with its $WASM_TRIPLE target"
    fi
}

# cargo of the wasm toolchain: `wasm_cargo build ...`.
wasm_cargo() {
    if [ "$WASM_MODE" = debian ]; then
        # rustup's shims come first on PATH: put Debian's cargo/rustc/rust-lld ahead of them.
        PATH="/usr/bin:$PATH" RUSTC=/usr/bin/rustc RUSTDOC=/usr/bin/rustdoc RUSTC_BOOTSTRAP=1 /usr/bin/cargo "$@"
    else
        cargo "$@"
    fi
}

# The wasm-bindgen crate version in Cargo.lock: the CLI must match it exactly.
wasm_bindgen_lock_version() {
    awk '$0 == "name = \"wasm-bindgen\"" { getline; gsub(/^version = "|"$/, ""); print; exit }' "$ROOT/Cargo.lock"
}

WASM_BINDGEN=''
ensure_wasm_bindgen() {
    [ -n "$WASM_BINDGEN" ] && return
    local want have_version=''
    want="$(wasm_bindgen_lock_version)"
    [ -n "$want" ] || die "no wasm-bindgen entry in Cargo.lock"
    for candidate in "$CARGO_BIN_DIR/wasm-bindgen" "$(command -v wasm-bindgen || true)"; do
        [ -n "$candidate" ] && [ -x "$candidate" ] || continue
        have_version="$("$candidate" --version 2>/dev/null | awk '{ print $2 }')"
        if [ "$have_version" = "$want" ]; then WASM_BINDGEN="$candidate" && return; fi
    done
    ensure_cargo
    say "installing wasm-bindgen-cli $want to match Cargo.lock${have_version:+ (found $have_version)}: once, several minutes"
    # Prefer the CLI's own lock file; fall back when the registry lacks one of its pinned versions.
    run env -u CARGO_TARGET_DIR cargo install --locked wasm-bindgen-cli --version "$want" ||
        run env -u CARGO_TARGET_DIR cargo install wasm-bindgen-cli --version "$want"
    WASM_BINDGEN="$CARGO_BIN_DIR/wasm-bindgen"
    [ "$("$WASM_BINDGEN" --version | awk '{ print $2 }')" = "$want" ] || die "$WASM_BINDGEN is not version $want"
}

ensure_node() {
    local pkgs=()
    have node || pkgs+=(nodejs)
    have npm || pkgs+=(npm)
    [ "${#pkgs[@]}" = 0 ] || apt_install "${pkgs[@]}"
}

# The browser for tests/e2e: $CHROMIUM, else Debian's chromium (installed with apt when missing).
CHROMIUM_BIN="${CHROMIUM:-/usr/bin/chromium}"
ensure_chromium() {
    [ -x "$CHROMIUM_BIN" ] && return
    [ -n "${CHROMIUM:-}" ] && die "CHROMIUM=$CHROMIUM is not an executable"
    apt_install chromium
    [ -x "$CHROMIUM_BIN" ] || die "apt installed chromium, but $CHROMIUM_BIN is missing"
}

# ------------------------------------------------------------------------------------------------ build

cmd_native() {
    ensure_cargo
    say "native release build"
    run cargo build --release
    say "built $TARGET_DIR/release/dreamuv"
}

# binaryen's wasm-opt: $WASM_OPT_BIN, else npm's binaryen (its wasm build reads every wasm feature rustc emits;
# Debian 12's binaryen 108 cannot parse the engine), installed once into $TARGET_DIR/tools/binaryen, else one
# on PATH. Empty when there is none (the modules are then kept as built).
BINARYEN_NPM_VERSION=132
WASM_OPT=''
ensure_wasm_opt() {
    [ -n "$WASM_OPT" ] && return 0
    local dir="$TARGET_DIR/tools/binaryen"
    if [ -n "${WASM_OPT_BIN:-}" ]; then
        WASM_OPT="$WASM_OPT_BIN"
        return 0
    fi
    # npm when it is there (node is not installed for this: the modules are fine unoptimised)
    if [ ! -x "$dir/node_modules/.bin/wasm-opt" ] && have node && have npm; then
        say "installing binaryen $BINARYEN_NPM_VERSION (wasm-opt) from npm into $dir: once"
        mkdir -p "$dir"
        run npm install --prefix "$dir" --no-audit --no-fund --no-save "binaryen@$BINARYEN_NPM_VERSION" ||
            warn "npm could not install binaryen into $dir"
    fi
    if [ -x "$dir/node_modules/.bin/wasm-opt" ]; then
        WASM_OPT="$dir/node_modules/.bin/wasm-opt"
    elif have wasm-opt; then
        WASM_OPT="$(command -v wasm-opt)"
    fi
    return 0
}

# wasm_opt LEVEL MODULE [FLAGS...]: wasm-opt a module in place (-O LEVEL and the further flags), with the
# features rustc enables by default for wasm32, plus simd128.
wasm_opt() {
    local level="$1" bg="$2" t0
    shift 2
    [ "${DREAMUV_WASM_OPT:-1}" != 0 ] || return 0
    ensure_wasm_opt
    if [ -z "$WASM_OPT" ]; then
        say "no wasm-opt (npm's binaryen could not be installed): keeping $(basename "$bg") as built"
        return 0
    fi
    t0="$(now)"
    if run "$WASM_OPT" "$level" --enable-simd --enable-bulk-memory --enable-nontrapping-float-to-int \
        --enable-sign-ext --enable-mutable-globals --enable-reference-types --enable-multivalue "$@" \
        -o "$bg.opt" "$bg" 2>"$bg.opt.log"; then
        say "wasm-opt $level: $(basename "$bg") $(($(wc -c <"$bg") / 1024)) -> $(($(wc -c <"$bg.opt") / 1024)) KiB in $(($(now) - t0)) s"
        mv "$bg.opt" "$bg"
    else
        # binaryen older than the wasm features rustc emits cannot parse every module (Debian 12's 108 cannot
        # read the engine, and it breaks the viewer's error path: do not install it from there)
        say "$("$WASM_OPT" --version) cannot optimise $(basename "$bg") ($(head -c 200 "$bg.opt.log" | head -1)): keeping it as built"
    fi
    rm -f "$bg.opt" "$bg.opt.log"
}

# wasm_build RUSTFLAGS TARGET_DIR CARGO_ARGS...: print the command, then run it with the wasm toolchain.
wasm_build() {
    local flags="$1" target="$2"
    shift 2
    printf '%s$ RUSTFLAGS=%q CARGO_TARGET_DIR=%q %s%s\n' "$BOLD" "$flags" "$target" \
        "$([ "$WASM_MODE" = debian ] && echo /usr/bin/cargo || echo cargo) $*" "$OFF"
    RUSTFLAGS="$flags" CARGO_TARGET_DIR="$target" wasm_cargo "$@"
}

# Three modules: the engine (package dreamuv-web, the shell over dreamuv: model, unwrap, metrics, glTF files,
# layout images; the page runs it in a worker), written out as dreamuv.js + dreamuv_bg.wasm; the lean engine
# (the same package without its default features `gltf` and `render`: plain arrays in and out, what the npm
# package's entry points load), dreamuv_lean.js + dreamuv_lean_bg.wasm; and the 3D view (dreamuv-viewer: wgpu;
# the page's main thread).
WASM_MODULES=(dreamuv_web:dreamuv dreamuv_viewer:dreamuv_viewer dreamuv_lean:dreamuv_lean) # artifact : name in www/pkg
cmd_wasm() {
    local t0 dir module crate name wasm bg raw gz
    t0="$(now)"
    ensure_cargo
    select_wasm_toolchain
    dir="$WASM_TARGET_BASE/$WASM_MODE"
    local base=(build --profile "$WASM_PROFILE" --target "$WASM_TRIPLE" --lib)
    [ "$WASM_MODE" = debian ] && base+=(-Z build-std=std,panic_abort)
    say "wasm32 build ($WASM_MODE) into $dir"
    # the lean engine first (one target directory: the two feature sets of dreamuv-web are cached side by
    # side, and the later build puts the full engine back at dreamuv_web.wasm); the viewer, built with other
    # flags, in a directory of its own
    local out="$dir/$WASM_TRIPLE/$WASM_PROFILE"
    wasm_build "$WASM_ENGINE_RUSTFLAGS" "$dir" "${base[@]}" -p dreamuv-web --no-default-features
    cp "$out/dreamuv_web.wasm" "$out/dreamuv_lean.wasm"
    wasm_build "$WASM_ENGINE_RUSTFLAGS" "$dir" "${base[@]}" -p dreamuv-web
    wasm_build "$WASM_RUSTFLAGS" "$dir/viewer" "${base[@]}" -p dreamuv-viewer
    cp "$dir/viewer/$WASM_TRIPLE/$WASM_PROFILE/dreamuv_viewer.wasm" "$out/dreamuv_viewer.wasm"

    ensure_wasm_bindgen
    say "JS glue into www/pkg"
    rm -rf "$PKG_DIR"
    for module in "${WASM_MODULES[@]}"; do
        crate="${module%%:*}" name="${module#*:}"
        wasm="$dir/$WASM_TRIPLE/$WASM_PROFILE/$crate.wasm"
        [ -f "$wasm" ] || die "the build produced no $wasm"
        run "$WASM_BINDGEN" --target web --out-dir "$PKG_DIR" --out-name "$name" "$wasm"
    done
    # the engines are hot: -O3 (binaryen 132: 10% smaller than built and no slower; -Os/-Oz are 2% smaller
    # still, but the model's unwraps run up to 1.2x slower in Node). Functions of one caller are inlined only
    # when small (300 nodes): a browser runs a module's functions with a baseline compiler first and compiles
    # a busy one again with its optimiser, used from that function's next call on. Inlining every one-caller
    # function made pipeline stages of 27-46 KB (the glTF reader, a mesh's flattening, the packer), run once
    # per unwrap: slow to the end of that call, and each a 100-300 ms optimising compile on a second core
    # (Node, the temple, the first unwrap of a process, medians of 9: 935 against 770 ms; later unwraps no
    # slower; 7 KB more)
    local one_caller=--one-caller-inline-max-function-size=300
    wasm_opt -O3 "$PKG_DIR/dreamuv_bg.wasm" "$one_caller"
    wasm_opt -O3 "$PKG_DIR/dreamuv_lean_bg.wasm" "$one_caller"
    # the viewer is not hot: smaller beats faster
    wasm_opt -Oz "$PKG_DIR/dreamuv_viewer_bg.wasm"
    # the shipped model, fetched by the page's worker
    if [ -f "$ROOT/crate/weights/default.safetensors" ]; then
        run cp "$ROOT/crate/weights/default.safetensors" "$PKG_DIR/default.safetensors"
    fi
    for module in "${WASM_MODULES[@]}"; do
        name="${module#*:}"
        bg="$PKG_DIR/${name}_bg.wasm"
        raw="$(wc -c <"$bg")"
        gz="$(gzip -9c "$bg" | wc -c)"
        say "www/pkg: ${name}_bg.wasm $((raw / 1024)) KiB ($((gz / 1024)) KiB gzip)"
    done
    cmd_codecs
    say "www/pkg ready in $(($(now) - t0)) s"
}

# The page's codecs for compressed glTF (KHR_draco_mesh_compression, EXT_meshopt_compression): www/codecs
# (glTF-Transform with draco3dgltf and meshoptimizer, pinned in its package-lock.json) bundled by esbuild into
# www/vendor/codecs.js, Draco's wasm beside it, so the page decodes such files offline. The page imports them
# only for a file that needs them; without Node.js they are not built and the page refuses those files.
CODECS_DIR="$ROOT/www/codecs"
VENDOR_DIR="$ROOT/www/vendor"
cmd_codecs() {
    if ! have node || ! have npm; then
        warn "no Node.js: www/vendor (the page's Draco and meshopt decoders) is not built (./build.sh setup installs Node.js)"
        return 0
    fi
    npm_deps_fresh "$CODECS_DIR" || { warn "npm could not install www/codecs: www/vendor is not built"; return 0; }
    rm -rf "$VENDOR_DIR" && mkdir -p "$VENDOR_DIR"
    # node: modules are only used under Node (draco3dgltf reads its wasm with them; the page passes the bytes in)
    run "$CODECS_DIR/node_modules/.bin/esbuild" "$CODECS_DIR/codecs.js" --bundle --format=esm --platform=browser \
        --target=es2022 --minify --external:"node:*" --log-level=warning --outfile="$VENDOR_DIR/codecs.js"
    cp "$CODECS_DIR/node_modules/draco3dgltf/draco_decoder_gltf.wasm" "$CODECS_DIR/node_modules/draco3dgltf/draco_encoder.wasm" "$VENDOR_DIR/"
    say "www/vendor: codecs.js $(($(wc -c <"$VENDOR_DIR/codecs.js") / 1024)) KiB, Draco's wasm $(($(cat "$VENDOR_DIR"/*.wasm | wc -c) / 1024)) KiB"
}

cmd_build() {
    cmd_native
    cmd_wasm
}

cmd_setup() {
    say "installing what is missing: Rust, the wasm32 toolchain, wasm-bindgen-cli, Node.js"
    ensure_cargo
    select_wasm_toolchain
    ensure_wasm_bindgen
    ensure_node
    ensure_wasm_opt
    ensure_chromium
    say "setup done: $(cargo --version), $("$WASM_BINDGEN" --version), node $(node --version), npm $(npm --version), $("${WASM_OPT:-false}" --version 2>/dev/null || echo 'no wasm-opt'), $("$CHROMIUM_BIN" --version 2>/dev/null | head -1)"
}

# ------------------------------------------------------------------------------------------------- test

STEP_NAMES=()
STEP_RESULTS=()
# step NAME COMMAND...: run COMMAND in a subshell with errexit, record PASS or FAIL, keep going.
step() {
    local name="$1" rc t0
    shift
    say "[$name]"
    t0="$(now)"
    set +e
    (set -e; "$@")
    rc=$?
    set -e
    STEP_NAMES+=("$name")
    if [ "$rc" = 0 ]; then STEP_RESULTS+=("PASS $(($(now) - t0))s"); else STEP_RESULTS+=("FAIL (exit $rc) $(($(now) - t0))s"); fi
    return 0
}
skip() {
    STEP_NAMES+=("$1")
    STEP_RESULTS+=("SKIP ($2)")
    say "[$1] skipped: $2"
}
step_failed() {
    local i
    for i in "${!STEP_NAMES[@]}"; do
        [ "${STEP_NAMES[$i]}" = "$1" ] && [[ "${STEP_RESULTS[$i]}" == FAIL* ]] && return 0
    done
    return 1
}

npm_deps() {
    local d
    ensure_node
    for d in "$@"; do
        if [ -f "$d/package-lock.json" ]; then
            run npm ci --prefix "$d" --no-audit --no-fund
        else
            run npm install --prefix "$d" --no-audit --no-fund
        fi
    done
}

# npm_deps DIR when its node_modules is missing or older than its package-lock.json.
npm_deps_fresh() {
    local d="$1"
    if [ ! -f "$d/node_modules/.package-lock.json" ] || [ "$d/package-lock.json" -nt "$d/node_modules/.package-lock.json" ]; then
        npm_deps "$d"
    fi
}

node_tests() {
    ensure_node
    run node --test --test-reporter=spec "$@"
}

# The page in headless Chromium: the tests start `./build.sh serve` on a free port and stop it again;
# screenshots and downloads go to $CARGO_TARGET_DIR/e2e.
e2e_tests() {
    ensure_node
    ensure_chromium
    npm_deps_fresh tests/e2e
    CHROMIUM="$CHROMIUM_BIN" run node --test --test-reporter=spec --test-concurrency=1 "$@"
    say "screenshots: $TARGET_DIR/e2e/"
}

cmd_test() {
    local t0 i passed=0 failed=0 skipped=0 failures=() npm_dirs=() node_tests=() e2e_tests=()
    t0="$(now)"
    ensure_cargo

    if cargo fmt --version >/dev/null 2>&1; then
        step "rustfmt" run cargo fmt --all --check
    else
        skip "rustfmt" "rustfmt not installed"
    fi
    # first: tests/io.rs runs the Khronos validator from tests/js
    for i in tests/js tests/node tests/e2e; do [ -f "$i/package.json" ] && npm_dirs+=("$i"); done
    if [ "${#npm_dirs[@]}" -gt 0 ]; then
        step "npm deps" npm_deps "${npm_dirs[@]}"
    else
        skip "npm deps" "no package.json under tests/js, tests/node or tests/e2e"
    fi

    step "cargo test" run cargo test --workspace
    step "wasm build" cmd_wasm

    shopt -s nullglob
    node_tests=(tests/node/*.test.mjs tests/js/*.test.mjs)
    shopt -u nullglob
    if step_failed "wasm build"; then
        skip "node tests" "the wasm build failed"
    elif [ "${#node_tests[@]}" = 0 ]; then
        skip "node tests" "no tests/node/*.test.mjs"
    else
        step "node tests" node_tests "${node_tests[@]}"
    fi

    if step_failed "wasm build"; then
        skip "npm package" "the wasm build failed"
    else
        step "npm package" cmd_package check
    fi

    shopt -s nullglob
    e2e_tests=(tests/e2e/*.test.mjs)
    shopt -u nullglob
    if step_failed "wasm build"; then
        skip "browser e2e" "the wasm build failed"
    elif [ "${#e2e_tests[@]}" = 0 ]; then
        skip "browser e2e" "no tests/e2e/*.test.mjs"
    else
        step "browser e2e" e2e_tests "${e2e_tests[@]}"
    fi

    printf '\n%stest summary%s\n' "$BOLD" "$OFF"
    for i in "${!STEP_NAMES[@]}"; do
        printf '  %-12s %s\n' "${STEP_NAMES[$i]}" "${STEP_RESULTS[$i]}"
        case "${STEP_RESULTS[$i]}" in
        PASS*) passed=$((passed + 1)) ;;
        SKIP*) skipped=$((skipped + 1)) ;;
        *) failed=$((failed + 1)) && failures+=("${STEP_NAMES[$i]}") ;;
        esac
    done
    if [ "$failed" -gt 0 ]; then
        printf '%sdreamuv test: FAILED: %d failed (%s), %d passed, %d skipped in %ds%s\n' "$RED" "$failed" \
            "$(IFS=,; echo "${failures[*]}" | sed 's/,/, /g')" "$passed" "$skipped" "$(($(now) - t0))" "$OFF"
        exit 1
    fi
    printf '%sdreamuv test: OK: %d passed, %d skipped in %ds%s\n' "$GREEN" "$passed" "$skipped" "$(($(now) - t0))" "$OFF"
}

# Record the golden files again (tests/golden.rs): each fixture's scores and layout image per method, in
# tests/golden/. The test compares with them otherwise; review `git diff --stat tests/golden` before committing.
cmd_golden() {
    ensure_cargo
    say "recording tests/golden/ (tests/golden.rs)"
    run env DREAMUV_BLESS=1 cargo test --release --test golden "$@"
    say "recorded: $(find tests/golden -type f | wc -l) files, $(du -sh tests/golden | cut -f1); review git diff --stat tests/golden"
}

# the npm package: www/pkg (the wasm engine, the viewer, the weights) and www/package (the entry points for
# typed arrays, three.js and glTF-Transform, their .d.ts, examples) with a generated package.json, packed
PACKAGE_FILES=(dreamuv.js dreamuv.d.ts dreamuv_bg.wasm dreamuv_bg.wasm.d.ts dreamuv_lean.js dreamuv_lean.d.ts
    dreamuv_lean_bg.wasm dreamuv_lean_bg.wasm.d.ts dreamuv_viewer.js dreamuv_viewer.d.ts dreamuv_viewer_bg.wasm
    dreamuv_viewer_bg.wasm.d.ts default.safetensors)
cmd_package() {
    local dir="$TARGET_DIR/package/dreamuv" version f tarball
    [ -f "$PKG_DIR/dreamuv_lean.js" ] || cmd_wasm
    version="$(sed -n 's/^version *= *"\(.*\)"/\1/p' "$ROOT/crate/Cargo.toml" | head -1)"
    rm -rf "$dir" && mkdir -p "$dir"
    for f in "${PACKAGE_FILES[@]}"; do
        [ -f "$PKG_DIR/$f" ] || die "www/pkg/$f is missing: run ./build.sh wasm"
        cp "$PKG_DIR/$f" "$dir/"
    done
    cp -r "$ROOT/www/package/." "$dir/"
    cat >"$dir/package.json" <<JSON
{
  "name": "dreamuv",
  "version": "$version",
  "description": "Artist-like UV unwrapping in WebAssembly: typed arrays, three.js and glTF-Transform entry points",
  "license": "MIT OR Apache-2.0",
  "type": "module",
  "main": "./index.js",
  "types": "./index.d.ts",
  "exports": {
    ".": { "types": "./index.d.ts", "default": "./index.js" },
    "./three": { "types": "./three.d.ts", "default": "./three.js" },
    "./gltf-transform": { "types": "./gltf-transform.d.ts", "default": "./gltf-transform.js" },
    "./engine": { "types": "./dreamuv.d.ts", "default": "./dreamuv.js" },
    "./viewer": { "types": "./dreamuv_viewer.d.ts", "default": "./dreamuv_viewer.js" },
    "./dreamuv_bg.wasm": "./dreamuv_bg.wasm",
    "./dreamuv_lean_bg.wasm": "./dreamuv_lean_bg.wasm",
    "./default.safetensors": "./default.safetensors"
  },
  "peerDependencies": { "three": ">=0.150.0", "@gltf-transform/core": ">=4.0.0" },
  "peerDependenciesMeta": { "three": { "optional": true }, "@gltf-transform/core": { "optional": true } },
  "sideEffects": false
}
JSON
    mkdir -p "$TARGET_DIR/package"
    tarball="$(cd "$TARGET_DIR/package" && npm pack "$dir" --silent)"
    say "packed $TARGET_DIR/package/$tarball ($(($(wc -c <"$TARGET_DIR/package/$tarball") / 1024)) KiB)"
    [ "${1:-}" = check ] && package_check "$TARGET_DIR/package/$tarball"
    return 0
}

# a real client: a temporary project installs the tarball beside three, glTF-Transform and the meshopt and
# Draco codecs from the registry, runs the package's examples (every entry point, compressed inputs) and
# validates the GLBs they write. Every ```js snippet of the package's README must be part of the example it
# names (tests/js/readme-snippets.mjs), so running the examples runs the snippets.
PACKAGE_EXAMPLES=(arrays three gltf-transform compressed) # the examples package_check runs
package_check() {
    local tarball="$1" tmp fixture f
    tmp="$(mktemp -d)"
    fixture="$ROOT/tests/fixtures/tool_axe.glb"
    for f in "$TARGET_DIR/package/dreamuv/examples"/*.mjs; do
        [[ " ${PACKAGE_EXAMPLES[*]} " == *" $(basename "$f" .mjs) "* ]] || die "$(basename "$f") is not run by the package check (PACKAGE_EXAMPLES)"
    done
    run node "$ROOT/tests/js/readme-snippets.mjs" "$TARGET_DIR/package/dreamuv/README.md" "$TARGET_DIR/package/dreamuv/examples"
    say "real client in $tmp: npm install $(basename "$tarball") three, glTF-Transform, meshoptimizer, draco3dgltf"
    (cd "$tmp" && npm init -y >/dev/null && npm install --no-audit --no-fund --silent "$tarball" three \
        @gltf-transform/core @gltf-transform/extensions @gltf-transform/functions draco3dgltf meshoptimizer)
    cp -r "$TARGET_DIR/package/dreamuv/examples" "$tmp/"
    run node "$tmp/examples/arrays.mjs"
    run node "$tmp/examples/three.mjs"
    run node "$tmp/examples/gltf-transform.mjs" "$fixture" "$tmp/out.glb"
    run node "$tmp/examples/compressed.mjs" "$fixture" "$tmp"
    run node "$ROOT/tests/js/validate.mjs" "$tmp/out.glb" "$tmp/meshopt.glb" "$tmp/draco.glb"
    rm -rf "$tmp"
}

cmd_sweep() {
    ensure_cargo
    say "the dataset sweep (tests/seams.rs, ignored by default): ${DREAMUV_SWEEP_SPLIT:-every split}, both seam modes"
    run cargo test --release --test seams every_dataset_mesh -- --ignored --nocapture "$@"
}

# ------------------------------------------------------------------------------------------ serve, bench

SERVE_PY='
import functools, http.server, sys
port, root = int(sys.argv[1]), sys.argv[2]
class Handler(http.server.SimpleHTTPRequestHandler):
    extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map,
                      ".wasm": "application/wasm", ".js": "text/javascript", ".mjs": "text/javascript"}
    def end_headers(self):
        self.send_header("Cache-Control", "no-store")  # always the freshly built package
        super().end_headers()
server = http.server.ThreadingHTTPServer(("127.0.0.1", port), functools.partial(Handler, directory=root))
print(f"serving {root} at http://127.0.0.1:{port}/  (Ctrl-C to stop)", flush=True)
try:
    server.serve_forever()
except KeyboardInterrupt:
    pass
'

cmd_serve() {
    local port="${1:-8080}" dir="${2:-}"
    [[ "$port" =~ ^[0-9]+$ ]] || die "port must be a number: $port"
    have python3 || die "python3 is needed to serve www/ (or serve the folder with any static server)"
    if [ -n "$dir" ]; then
        # another build of the page (a copy of www/ from another commit, for benchmarks), served as it is
        [ -f "$dir/index.html" ] && [ -f "$dir/pkg/dreamuv_bg.wasm" ] || die "$dir holds no built page (index.html, pkg/)"
        say "demo ($dir): http://127.0.0.1:$port/"
        exec python3 -c "$SERVE_PY" "$port" "$dir"
    fi
    if [ ! -f "$PKG_DIR/dreamuv.js" ] || [ ! -f "$PKG_DIR/dreamuv_bg.wasm" ]; then
        say "www/pkg is missing: building it"
        cmd_wasm
    fi
    [ -f "$VENDOR_DIR/codecs.js" ] || cmd_codecs
    say "demo: http://127.0.0.1:$port/"
    exec python3 -c "$SERVE_PY" "$port" "$ROOT/www"
}

cmd_bench() {
    cmd_native
    say "native benchmark"
    run "$TARGET_DIR/release/dreamuv" bench "$@"
    if [ -f "$PKG_DIR/dreamuv_bg.wasm" ]; then
        ensure_node
        say "wasm benchmark (Node $(node --version))"
        run node tests/node/bench.mjs
        ensure_chromium
        npm_deps_fresh tests/e2e
        say "browser benchmark: time to first result per sample in headless Chromium"
        CHROMIUM="$CHROMIUM_BIN" run node tests/e2e/bench.mjs
    else
        say "www/pkg is not built (./build.sh wasm): skipping the wasm benchmark"
    fi
}

# ./build.sh seams-table [split] [every]: protocol B with new seams (--reseam) on every EVERY-th mesh of a
# dataset split (default val, every 1), this crate's classical methods on the learned seams (rows `method`)
# and on the heuristic ones (rows `method@heuristic-seams`), and xatlas, side by side: the Node
# bench (tests/node/xatlas.mjs: watlas via glTF-Transform, the same padding and resolution) writes xatlas's
# layouts and timings to $TARGET_DIR/xatlas/<split>-every<N>/, then `dreamuv eval --external xatlas=...` scores
# them with the same metrics (seams against the artist's included) into docs/results-seams-<split>.md.
# Dataset: $DREAMUV_DATA (default ../shared/datasets/oad, a folder with manifest.jsonl); methods:
# $DREAMUV_SEAMS_METHODS (default gt,lscm+align,lscm+rectify).
cmd_seams_table() {
    local split="${1:-val}" every="${2:-1}" data="${DREAMUV_DATA:-../shared/datasets/oad}" dir rel out tmp
    local methods="${DREAMUV_SEAMS_METHODS:-gt,lscm+align,lscm+rectify}"
    [[ "$every" =~ ^[1-9][0-9]*$ ]] || die "every must be a positive number: $every"
    [ -f "$data/manifest.jsonl" ] || die "$data/manifest.jsonl not found (set DREAMUV_DATA to the dataset folder)"
    ensure_cargo
    run cargo build --release -p dreamuv
    ensure_node
    [ -d tests/node/node_modules/watlas ] || npm_deps tests/node
    dir="$TARGET_DIR/xatlas/$split-every$every"
    rel="$(realpath -m --relative-to="$ROOT" "$dir" 2>/dev/null || echo "$dir")"
    out="docs/results-seams-$split.md"
    rm -rf "$dir"
    say "xatlas layouts of $split (every $every) into $rel"
    # files xatlas fails on are logged and skipped; dreamuv eval then reports them as failed files
    run node tests/node/xatlas.mjs --data "$data" --split "$split" --every "$every" --out "$rel" || warn "xatlas failed on some files"
    say "protocol B table into $out"
    run "$TARGET_DIR/release/dreamuv" eval "$data" --split "$split" --every "$every" --protocol b --reseam \
        --seams learned --also-seams heuristic --method "$methods" --external "xatlas=$rel" --out "$out"
    tmp="$(mktemp)"
    {
        printf '<!-- made by `./build.sh seams-table %s %s`; do not edit by hand -->\n' "$split" "$every"
        sed -n '1,/^# /p' "$out"
        printf '\nMade by `./build.sh seams-table %s %s`: the `xatlas` row is xatlas (watlas %s via glTF-Transform %s, `groupBy: "scene"`, padding 4 texels at resolution 1024 like dreamuv, re-packed to exactly 1024² where xatlas missed it) run by `node tests/node/xatlas.mjs --data %s --split %s --every %s --out %s` on the welded positions alone (TEXCOORD_n and NORMAL dropped); its `ms` is that unwrap alone, one file at a time in one Node thread (wasm), against native Rust on worker threads for the other rows. Then:\n' \
            "$split" "$every" "$(node -p 'require("./tests/node/node_modules/watlas/package.json").version')" \
            "$(node -p 'require("./tests/node/node_modules/@gltf-transform/core/package.json").version')" "$data" "$split" "$every" "$rel"
        sed '1,/^# /d' "$out"
    } >"$tmp"
    mv "$tmp" "$out"
    say "wrote $out"
}

# ------------------------------------------------------------------------------------------------- fuzz

FUZZ_DIR="$ROOT/crate/fuzz"

# The cargo that builds the fuzz targets: nightly where rustup has it, else this toolchain with its
# unstable flags unlocked (libFuzzer's sanitizer coverage needs -Z flags).
fuzz_cargo() {
    if have rustup && cargo +nightly --version >/dev/null 2>&1; then
        echo "cargo +nightly"
    else
        echo "env RUSTC_BOOTSTRAP=1 cargo"
    fi
}

# ./build.sh fuzz [seconds] [target...]: every target (or the named ones) under libFuzzer for SECONDS each.
# The working corpus grows in $TARGET_DIR/fuzz/corpus/<target> (seeded from crate/fuzz/seeds and the
# fixtures); a crash is saved to $TARGET_DIR/fuzz/artifacts/<target>/ and must become a file in
# crate/fuzz/regressions/<target>/ (replayed by tests/fuzz.rs) with its fix.
cmd_fuzz() {
    local secs="${1:-60}" fc t corpus art log runs status failed=0 targets=()
    [ $# -gt 0 ] && shift
    [[ "$secs" =~ ^[0-9]+$ ]] || die "seconds must be a number: $secs"
    ensure_cargo
    have cargo-fuzz || run cargo install cargo-fuzz --locked
    have g++ || have clang++ || apt_install g++
    if [ $# -gt 0 ]; then targets=("$@"); else
        for t in "$FUZZ_DIR"/fuzz_targets/*.rs; do targets+=("$(basename "$t" .rs)"); done
    fi
    fc="$(fuzz_cargo)"
    say "building the fuzz targets ($fc fuzz build, release with debug assertions)"
    (cd "$ROOT/crate" && run $fc fuzz build -O --debug-assertions)
    mkdir -p "$TARGET_DIR/fuzz"
    printf '| target | seconds | runs | corpus | result |\n|---|---|---|---|---|\n' >"$TARGET_DIR/fuzz/summary.md"
    for t in "${targets[@]}"; do
        corpus="$TARGET_DIR/fuzz/corpus/$t"
        art="$TARGET_DIR/fuzz/artifacts/$t"
        log="$TARGET_DIR/fuzz/$t.log"
        mkdir -p "$corpus" "$art" "$FUZZ_DIR/seeds/$t"
        case "$t" in import | roundtrip) cp -n "$ROOT"/tests/fixtures/*.glb "$ROOT"/tests/fixtures/*.gltf "$corpus/" ;; esac
        [ -d "$FUZZ_DIR/regressions/$t" ] && cp -n "$FUZZ_DIR/regressions/$t"/* "$corpus/" 2>/dev/null
        say "[fuzz $t] ${secs}s"
        set +e
        (cd "$ROOT/crate" && $fc fuzz run -O --debug-assertions "$t" "$corpus" "$FUZZ_DIR/seeds/$t" -- \
            -max_total_time="$secs" -timeout=60 -rss_limit_mb=4096 -artifact_prefix="$art/" -print_final_stats=1) >"$log" 2>&1
        status=$?
        set -e
        runs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)"
        if [ "$status" = 0 ]; then
            printf '| %s | %s | %s | %s | no finding |\n' "$t" "$secs" "${runs:-?}" "$(ls "$corpus" | wc -l)" >>"$TARGET_DIR/fuzz/summary.md"
        else
            failed=$((failed + 1))
            printf '| %s | %s | %s | %s | **finding** (%s) |\n' "$t" "$secs" "${runs:-?}" "$(ls "$corpus" | wc -l)" \
                "$(ls "$art" | head -1)" >>"$TARGET_DIR/fuzz/summary.md"
            warn "$t: a finding; the input is in $art/ and the log in $log. Add it to crate/fuzz/regressions/$t/ with the fix."
            tail -40 "$log" >&2
        fi
    done
    cat "$TARGET_DIR/fuzz/summary.md"
    [ "$failed" = 0 ] || die "$failed fuzz target(s) found a problem"
}

cmd_help() {
    cat <<EOF
usage: ./build.sh [command] [args]

  build            (default) native release build, then the wasm package: www/pkg/dreamuv.js + dreamuv_bg.wasm
  native           native release build only: $TARGET_DIR/release/dreamuv
  wasm             wasm32 build of crate/web (dreamuv-web: the engine, and without its default features the
                   lean engine) and crate/viewer (dreamuv-viewer) + JS glue (wasm-bindgen --target web) into
                   www/pkg only: dreamuv.js, dreamuv_lean.js, dreamuv_viewer.js; then wasm-opt
                   (npm's binaryen, installed once into $TARGET_DIR/tools/binaryen); then codecs
  codecs           the page's decoders for Draco- and meshopt-compressed files (www/codecs: glTF-Transform,
                   draco3dgltf, meshoptimizer) bundled into www/vendor; part of wasm
  test             what CI runs: cargo fmt --check (if rustfmt is installed), cargo test --workspace,
                   the wasm build, npm deps of tests/js, tests/node and tests/e2e, node --test
                   tests/node/*.test.mjs, then the page in headless Chromium (tests/e2e, screenshots in
                   $TARGET_DIR/e2e); ends with a summary line and exits non-zero on any failure
  golden           record the golden files of tests/golden.rs again (DREAMUV_BLESS=1 cargo test --release
                   --test golden): per fixture and method the scores (JSON) and the layout (PNG) in tests/golden/
  package [check]  the npm package (target/package/dreamuv-<version>.tgz): the engine, viewer and weights of
                   www/pkg with the entry points of www/package (unwrapArrays, dreamuv/three, dreamuv/gltf-transform);
                   check: a temporary project installs it beside three and @gltf-transform/core from the registry
                   and runs its examples (./build.sh test does)
  sweep            every dataset mesh with its UVs stripped, both seam modes: unwrap, write, read back; no flip,
                   mirrored island or overlap in the written files, counts printed (tests/seams.rs, ignored by
                   default; \$DREAMUV_DATASET, \$DREAMUV_SWEEP_SPLIT=test for one split; tens of minutes)
  serve [port]     build www/pkg if missing, then serve www/ at http://127.0.0.1:PORT/ (default 8080)
                   (serve PORT DIR: another built copy of www/ instead, as it is)
  bench [args]     target/release/dreamuv bench [args], then, when www/pkg is built, the wasm benchmark
                   (tests/node/bench.mjs) and the page in headless Chromium (tests/e2e/bench.mjs: wasm size,
                   time to the first result per sample)
  fuzz [s] [t...]  each fuzz target (crate/fuzz: import, import_files, charts, metrics, sampler, roundtrip),
                   or the named ones, under libFuzzer for s seconds (default 60); installs cargo-fuzz; table in
                   $TARGET_DIR/fuzz/summary.md. ./build.sh test replays the corpus (tests/fuzz.rs)
  seams-table [split] [every]
                   protocol B on new seams (--reseam) for every EVERY-th mesh of a dataset split (default val 1):
                   xatlas layouts from tests/node/xatlas.mjs (npm deps of tests/node), then dreamuv eval
                   --external xatlas=... into docs/results-seams-<split>.md (dataset: \$DREAMUV_DATA, default
                   ../shared/datasets/oad; methods: \$DREAMUV_SEAMS_METHODS)
  setup            install what is missing (needs root for apt): Rust, a wasm32 toolchain, wasm-bindgen-cli
                   at the version in Cargo.lock, Node.js and npm, wasm-opt (npm's binaryen), Debian's chromium
  help             this text

wasm32: rustup's target where 'rustup target add $WASM_TRIPLE' works, else Debian's
${DEBIAN_WASM_PACKAGES[*]} with -Z build-std (installed with apt when run as root).
Environment: CARGO_TARGET_DIR, DREAMUV_WASM_TARGET_DIR, DREAMUV_WASM_TOOLCHAIN=auto|rustup|debian, DREAMUV_WASM_OPT=0,
WASM_OPT_BIN (wasm-opt: default npm's binaryen $BINARYEN_NPM_VERSION, installed into \$CARGO_TARGET_DIR/tools/binaryen),
CHROMIUM (the browser for tests/e2e, default /usr/bin/chromium).
EOF
}

cmd="${1:-build}"
[ $# -gt 0 ] && shift
case "$cmd" in
build) cmd_build "$@" ;;
native) cmd_native "$@" ;;
wasm) cmd_wasm "$@" ;;
codecs) cmd_codecs "$@" ;;
test) cmd_test "$@" ;;
golden) cmd_golden "$@" ;;
sweep) cmd_sweep "$@" ;;
package) cmd_package "$@" ;;
serve) cmd_serve "$@" ;;
bench) cmd_bench "$@" ;;
fuzz) cmd_fuzz "$@" ;;
seams-table) cmd_seams_table "$@" ;;
setup) cmd_setup "$@" ;;
help | -h | --help) cmd_help ;;
*) cmd_help >&2 && die "unknown command: $cmd" ;;
esac
