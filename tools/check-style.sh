#!/usr/bin/env bash
# The style gate of docs/conventions.md, run by the test suite (tests/style):
#   format  every tracked C++ file is formatted with the project's .clang-format (clang-format 14);
#   size    no source file outside tests/ and bench/ over 600 lines and no function there over 150
#           (function extents from universal-ctags; generated tables are not tracked sources).
# Usage: tools/check-style.sh format|size [REPO_ROOT]. Prints each offence and exits 1 if there is one.
set -euo pipefail
what=${1:?usage: check-style.sh format|size [root]}
root=${2:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$root"
max_file_lines=600
max_function_lines=150

tracked_sources() { git ls-files -- '*.cpp' '*.h' '*.cc' '*.hpp' '*.inc'; }
shipped_sources() { tracked_sources | grep -vE '^(tests|bench)/' || true; }

case "$what" in
  format)
    command -v clang-format >/dev/null || { echo "clang-format is not installed (packages.txt lists it)"; exit 1; }
    out=$(tracked_sources | xargs clang-format --dry-run --Werror 2>&1 | grep -E '^[^ ].*: error:' || true)
    if [ -n "$out" ]; then
      echo "$out" | cut -d: -f1 | sort -u | sed 's/^/not formatted: /'
      echo "fix: clang-format -i <file> (the project's .clang-format)"
      exit 1
    fi
    ;;
  size)
    command -v ctags >/dev/null || { echo "universal-ctags is not installed (packages.txt lists it)"; exit 1; }
    bad=0
    while read -r lines file; do
      [ "$file" = total ] && continue
      if [ "$lines" -gt "$max_file_lines" ]; then
        echo "$file: $lines lines (limit $max_file_lines: split it by concept)"; bad=1
      fi
    done < <(shipped_sources | xargs wc -l)
    while read -r length name file line; do
      if [ "$length" -gt "$max_function_lines" ]; then
        echo "$file:$line: function $name is $length lines (limit $max_function_lines)"; bad=1
      fi
    done < <(shipped_sources | grep -E '\.(cpp|cc)$' |
             xargs ctags -x --kinds-c++=f --fields=+e --_xformat='%{end} %{line} %N %F' -o - 2>/dev/null |
             awk '$1 != "" { print $1 - $2 + 1, $3, $4, $2 }')
    exit $bad
    ;;
  *) echo "unknown check '$what' (format|size)"; exit 2 ;;
esac
