#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 60) each, with cargo fuzz on the nightly
# toolchain, from seed corpora made of the example scenes and meshes. A crash stops the run
# with the input saved under fuzz/artifacts/TARGET/; turn it into a regression test (see
# tests/it/hardening.rs) before fixing it.
#
#     fuzz/run.sh 300          # five minutes per target
#     fuzz/run.sh 10 scene     # one target
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
seconds=${1:-60}
shift || true
targets=("$@")
((${#targets[@]})) || targets=(scene obj render formula)

command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
rustup toolchain list | grep -q '^nightly' || { echo "fuzz/run.sh: needs a nightly toolchain" >&2; exit 1; }

for t in "${targets[@]}"; do
    corpus="corpus/$t"
    mkdir -p "$corpus"
    case "$t" in
        scene|render) seeds=(../examples/*.toml ../benches/scenes/perf_10k.toml) ;;
        obj) seeds=(../examples/models/*.obj ../tests/data/*.obj ../benches/scenes/*.obj) ;;
        formula) seeds=()
            # The named surfaces' kinds of formula, one per seed file.
            i=0
            for f in "x^2 + y^2 + z^2 - 1" "(abs(x)^4 + abs(z)^4)^1 + abs(y)^4 - 1" \
                "sin(pi*x)*cos(pi*y) + sin(pi*y)*cos(pi*z)" "(2 + cos(u/2)*sin(v))*cos(u)" \
                "pow(u, 2) - min(v, 1) + max(u, v) / sqrt(exp(ln(2)))" "cos(u" "x^^2"; do
                printf '%s' "$f" > "$corpus/seed_formula_$i"; i=$((i + 1))
            done ;;
        *) seeds=() ;;
    esac
    for f in "${seeds[@]}"; do
        cp -f "$f" "$corpus/seed_$(basename "$(dirname "$f")")_$(basename "$f")"
    done
    echo "== fuzz $t for ${seconds}s"
    # Slow inputs (a large generated mesh) are reported as slow, not as crashes; memory is
    # bounded below the machine's.
    cargo +nightly fuzz run "$t" "$corpus" -- \
        -max_total_time="$seconds" -rss_limit_mb=6144 -timeout=60 -print_final_stats=1 \
        2>&1 | grep -E "^(==|#[0-9]+.*DONE|stat::number_of_executed_units|stat::peak_rss_mb|.*(ERROR|panicked|deadly|SUMMARY))" || true
    if compgen -G "artifacts/$t/crash-*" >/dev/null || compgen -G "artifacts/$t/oom-*" >/dev/null; then
        echo "fuzz/run.sh: $t found a failing input: $(ls artifacts/$t)" >&2
        exit 1
    fi
done
