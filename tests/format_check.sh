#!/usr/bin/env bash
# ctest FormatCheck: every C++ file of the project is as clang-format-14 writes it with the
# project's .clang-format. Exit 0 formatted, 1 not (the files and the first lines that
# differ are printed), 77 (skipped) when clang-format 14 is not found: another version
# formats differently, so its verdict would not be the project's.
set -uo pipefail
root=${1:?usage: format_check.sh ROOT}
cf=$(command -v clang-format-14 || true)
if [ -z "$cf" ]; then
  echo "FormatCheck: clang-format-14 not found (Debian package clang-format; .ci/setup installs it): skipped"
  exit 77
fi
cd "$root"
mapfile -t files < <(find kernels backends driver tests bench -name '*.cpp' -o -name '*.hpp' | sort)
bad=0
for f in "${files[@]}"; do
  if ! out=$("$cf" --style=file --dry-run --Werror "$f" 2>&1); then
    bad=$((bad + 1))
    echo "$out" | head -6
  fi
done
echo "FormatCheck: ${#files[@]} files, $bad not formatted (fix: clang-format-14 -i FILE)"
[ "$bad" -eq 0 ]
