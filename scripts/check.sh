#!/usr/bin/env bash
# Static checks of the tree, run by CI before the tests (each fails the run):
#   format  every tracked C++ file is as clang-format-14 formats it (.clang-format)
#   purity  core/ includes no gRPC, protobuf or logging header (core is numerics and geometry)
#   bench   the README's and bench/README.md's figure tables are what bench/results/ renders
# scripts/check.sh [format|purity|bench]... runs the named checks (default: all);
# scripts/check.sh --fix-format rewrites the files instead of checking them.
set -euo pipefail
cd "$(dirname "$0")/.."

if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi

cpp_files() { git ls-files -- '*.cpp' '*.h' '*.cc' '*.hpp'; }

clang_format() {
  if ! command -v clang-format-14 >/dev/null; then
    DEFORM_EXTRA_PACKAGES="clang-format-14" ./scripts/install-deps.sh
  fi
  clang-format-14 "$@"
}

check_format() {
  local bad=0
  while IFS= read -r f; do
    if ! clang_format --dry-run --Werror "$f" >/dev/null 2>&1; then
      echo "check: $f is not formatted (scripts/check.sh --fix-format)" >&2
      bad=1
    fi
  done < <(cpp_files)
  return $bad
}

check_purity() {
  # Headers of the wire and of logging; core/io may use Draco (its codec), nothing else.
  local pattern='#include *[<"](grpc|grpcpp|google/protobuf|spdlog|fmt/|absl/|prometheus)'
  local hits
  hits=$(git ls-files core | xargs grep -nE "$pattern" -- 2>/dev/null || true)
  hits+=$(git ls-files core | xargs grep -nE '#include *"[^"]*\.pb\.h"' -- 2>/dev/null || true)
  if [[ -n "$hits" ]]; then
    echo "check: core/ must not include gRPC, protobuf or logging headers:" >&2
    echo "$hits" >&2
    return 1
  fi
}

check_bench() {
  if [[ -f scripts/render_bench.py ]]; then
    python3 scripts/render_bench.py --check
  fi
}

if [[ "${1:-}" == "--fix-format" ]]; then
  while IFS= read -r f; do clang_format -i "$f"; done < <(cpp_files)
  exit 0
fi

checks=("$@")
[[ ${#checks[@]} -eq 0 ]] && checks=(format purity bench)
status=0
for c in "${checks[@]}"; do
  case "$c" in
    format) check_format || status=1 ;;
    purity) check_purity || status=1 ;;
    bench) check_bench || status=1 ;;
    *) echo "check.sh: unknown check '$c' (format, purity, bench)" >&2; exit 2 ;;
  esac
  [[ $status -eq 0 ]] && echo "check: $c ok"
done
exit $status
