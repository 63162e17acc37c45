#!/usr/bin/env bash
# tests/run.sh OUT BINDIR: the whole suite for one build variant.
#   1. every unit-test binary OUT/tests/test_* (each test forks; each binary
#      also runs under a wall-clock timeout here),
#   2. every end-to-end script tests/e2e_*.sh (real processes, real files),
#   3. the reference images (tests/reference.sh; skips without ../shared).
# Exits non-zero if anything failed; prints a summary line per part.
set -u
OUT=${1:?usage: tests/run.sh OUT BINDIR}
BINDIR=${2:?usage: tests/run.sh OUT BINDIR}
TIMEOUT=${TESSERA_TEST_TIMEOUT:-600}
export TESSERA_BIN="$BINDIR/tessera" TESSERA_BINDIR="$BINDIR" TESSERA_OUT="$OUT"
failed=()
echo "== unit tests ($OUT)"
for t in "$OUT"/tests/test_*; do
    [ -x "$t" ] || continue
    case "$t" in *.o|*.d|*/evil_peer) continue;; esac
    if ! timeout "$TIMEOUT" "$t"; then failed+=("$(basename "$t")"); fi
done
echo "== end-to-end tests"
for s in tests/e2e_*.sh; do
    [ -f "$s" ] || continue
    if ! timeout "$TIMEOUT" bash "$s"; then failed+=("$(basename "$s")"); fi
done
echo "== reference images"
if ! timeout "$TIMEOUT" bash tests/reference.sh "$BINDIR"; then failed+=(reference.sh); fi
if [ ${#failed[@]} -ne 0 ]; then
    echo "FAILED (${OUT}): ${failed[*]}"
    exit 1
fi
echo "ALL PASSED (${OUT})"
