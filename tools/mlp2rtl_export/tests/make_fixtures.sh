#!/usr/bin/env bash
# Regenerate tools/mlp2rtl_export/tests/fixtures with the pinned libraries (venvs from
# libs-venv.sh, made on first use), then run the fixture tests on the result.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
kpy="$("$here/libs-venv.sh" keras | tail -1)"
tpy="$("$here/libs-venv.sh" torch | tail -1)"
qpy="$("$here/libs-venv.sh" qkeras-tf | tail -1)"
hpy="$("$here/libs-venv.sh" hgq2 | tail -1)"
KERAS_BACKEND=jax "$kpy" "$here/make_fixtures.py" keras
"$qpy" "$here/make_fixtures.py" keras-tf
KERAS_BACKEND=jax "$hpy" "$here/make_fixtures.py" hgq2
"$tpy" "$here/make_fixtures.py" torch
"$kpy" -m unittest discover -s "$here" -p 'test_fixtures.py'
