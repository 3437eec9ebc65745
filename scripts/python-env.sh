#!/usr/bin/env bash
# Create (if missing) a Python venv at the repo root and install a pinned requirements file into
# it: by default .venv with python/requirements-test.txt (the tests), or VENV with REQUIREMENTS
# (`bash scripts/python-env.sh .venv-bench python/requirements-bench.txt` for the benchmarks).
# Idempotent: the install runs only when the sha256 of the requirements file differs from the
# venv's stamp, so a re-run is instant and silent. Needs python3 >= 3.11 with the venv module
# ($PYTHON overrides) and PyPI access.
#   bash scripts/python-env.sh && .venv/bin/python -m pytest python/tests
set -euo pipefail
cd "$(dirname "$0")/.."

venv="${1:-.venv}"
req="${2:-python/requirements-test.txt}"
stamp="$venv/.requirements.sha"
python="${PYTHON:-python3}"

[[ -f "$req" ]] || { echo "python-env: $req missing" >&2; exit 1; }
if command -v sha256sum >/dev/null; then
  want="$(sha256sum "$req" | cut -d' ' -f1)"
else
  want="$(shasum -a 256 "$req" | cut -d' ' -f1)"
fi

# Fast path: venv present and installed from this very requirements file.
if [[ -x "$venv/bin/python" && -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
  exit 0
fi

if [[ ! -x "$venv/bin/python" ]]; then
  command -v "$python" >/dev/null || { echo "python-env: $python not found" >&2; exit 1; }
  "$python" -c 'import sys; sys.exit(sys.version_info < (3, 11))' || {
    echo "python-env: $python is $("$python" -V 2>&1); the pins need Python >= 3.11" >&2
    exit 1
  }
  echo "python-env: creating $venv" >&2
  rm -rf "$venv" # a half-made venv (interrupted run) is rebuilt from scratch
  "$python" -m venv "$venv" || {
    echo "python-env: '$python -m venv' failed (on Debian: apt-get install python3-venv)" >&2
    exit 1
  }
fi

echo "python-env: installing $req into $venv" >&2
rm -f "$stamp"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$req"
echo "$want" >"$stamp"
