#!/bin/sh
# The whole test suite, as `./dev test` runs it. ARGS go to every `cargo test`
# (cargo's options, before any `--`); `./dev test --once [ARGS]` runs the
# first pass alone.
#
# Embree picks its kernels by the processor, and its floats differ between
# kernels by an ulp or so; this crate has AVX paths beside its SSE2 ones. So
# the suite runs once as this machine chooses, then once as each kind of
# x86-64 machine would that this one can stand in for:
#   - for each instruction set Embree can be pinned to here (`ulpray
#     embree-isas`), the whole suite with Embree pinned to it
#     (ULPRAY_EMBREE_ISA);
#   - where that set has no AVX (sse2, sse4.2), with this crate's AVX paths
#     switched off too (ULPRAY_SIMD=sse2), as on a processor without AVX.
# Every pass goes on past a failing test binary (--no-fail-fast); the script
# runs them all, then exits non-zero if any failed, naming those passes.
set -u
cd "$(dirname "$0")/.."
once=false
if [ "${1:-}" = "--once" ]; then
    once=true
    shift
fi
status=0
failed=""
pass() {
    label=$1
    shift
    echo "== suite pass: $label" >&2
    if ! "$@"; then
        status=1
        failed="$failed [$label]"
    fi
}
# the first pass and the listing see the machine as it is, whatever the
# caller's environment pins
pass "as the machine chooses" env -u ULPRAY_EMBREE_ISA -u ULPRAY_SIMD \
    cargo test --release --workspace --no-fail-fast "$@"
if [ "$once" = false ]; then
    isas=$(env -u ULPRAY_EMBREE_ISA -u ULPRAY_SIMD \
        cargo run --release --quiet --bin ulpray -- embree-isas) || {
        echo "error: could not list the instruction sets Embree can be pinned to" >&2
        exit 1
    }
    for isa in $isas; do
        case "$isa" in
            sse2 | sse4.2) simd=sse2 ;;
            *) simd=auto ;;
        esac
        pass "embree $isa, simd $simd" env ULPRAY_EMBREE_ISA="$isa" ULPRAY_SIMD="$simd" \
            cargo test --release --workspace --no-fail-fast "$@"
    done
fi
if [ $status -ne 0 ]; then
    echo "error: the suite failed in these passes:$failed" >&2
fi
exit $status
