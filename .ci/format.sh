#!/usr/bin/env bash
# The one-off switch to ruff format (issue 26 item 5): a formatter owns the layout.
#
#   .ci/format.sh [ROOT]      (ROOT: a checkout, default the one this script is in)
#
# 1. strips every `# fmt: skip` marker from the tracked Python files of src tests examples
#    benchmarks docs .ci, keeping any other comment on the line:
#        x = f(a,  b)  # fmt: skip                      ->  x = f(a,  b)
#        ...  # pragma: no cover - numba  # fmt: skip   ->  ...  # pragma: no cover - numba
#        ...  # fmt: skip  # pragma: no cover - numba   ->  ...  # pragma: no cover - numba
#        ...  # fmt: skip  (an allowance is ...)        ->  ...  # (an allowance is ...)
#    and fails if any marker is left;
# 2. runs `ruff format` over the same folders (the settings: pyproject.toml, [tool.ruff]);
# 3. runs `ruff check` (the isort rule I and the formatter must agree) and names every line
#    the formatter left over the line length (E501: long strings and comments it cannot split).
# Run it once, on a clean tree, and commit the result as its own commit; CI then keeps it
# with `ruff format --check` (.ci/run, lint step). Needs ruff on PATH or RUFF=/path/to/ruff.
set -euo pipefail
root="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
ruff="${RUFF:-ruff}"
cd "$root"
dirs=(src tests examples benchmarks docs .ci)
mapfile -t files < <(git ls-files -- "${dirs[@]}" | grep -E '\.pyi?$' || true)
[ "${#files[@]}" -gt 0 ] || { echo "format: no Python files under ${dirs[*]} in $root" >&2; exit 1; }
sed -i -E \
  -e 's/[ ]*# fmt: skip[ ]*$//' \
  -e 's/# fmt: skip[ ]+#/#/' \
  -e 's/# fmt: skip[ ]+/# /' \
  -- "${files[@]}"
if left=$(grep -n "fmt: skip" -- "${files[@]}"); then
  echo "format: markers left:" >&2
  echo "$left" >&2
  exit 1
fi
"$ruff" format -- "${dirs[@]}"
"$ruff" check -- "${dirs[@]}" || {
  echo "format: ruff check fails on the formatted tree (see above)" >&2
  exit 1
}
echo "format: done; lines over the limit are listed by ruff check above (none if it passed)"
