#!/usr/bin/env bash
# Create (once) the Python virtual environment the hls4ml peer check runs in.
#
#   tools/hls4ml_peer/setup.sh        prints the venv's python on its last line
#
# The venv lives at ${MLP2RTL_PEER_VENV:-$HOME/.cache/mlp2rtl/hls4ml-venv} and
# holds the pinned packages below (hls4ml 1.3.0 with Keras 3 on JAX, CPU only).
# A venv is reused when its stamp file names the same pins; otherwise it is
# rebuilt. PYTHON picks the interpreter that creates it (default python3,
# 3.10+). Concurrent runs wait for each other (flock, when available).
# MLP2RTL_VENV_PINS (space-separated pins) and MLP2RTL_VENV_IMPORTS (modules
# to import as a check) make other venvs the same way (tools/da4ml/setup.sh).
set -euo pipefail

VENV="${MLP2RTL_PEER_VENV:-$HOME/.cache/mlp2rtl/hls4ml-venv}"
PYTHON="${PYTHON:-python3}"
if [[ -n "${MLP2RTL_VENV_PINS:-}" ]]; then
    read -r -a PINS <<< "$MLP2RTL_VENV_PINS"
else
    PINS=(hls4ml==1.3.0 keras==3.15.1 quantizers==1.2.2 "jax[cpu]==0.10.2" numpy==2.4.6)
fi
IMPORTS="${MLP2RTL_VENV_IMPORTS:-hls4ml, keras, numpy}"
STAMP_TEXT="pins: ${PINS[*]}"
STAMP="$VENV/.mlp2rtl-peer-stamp"

mkdir -p "$(dirname "$VENV")"
if command -v flock >/dev/null; then
    exec 9>"$VENV.lock"
    flock 9
fi

if [[ -f "$STAMP" && "$(cat "$STAMP")" == "$STAMP_TEXT" && -x "$VENV/bin/python" ]]; then
    echo "$VENV/bin/python"
    exit 0
fi

command -v "$PYTHON" >/dev/null || { echo "setup.sh: $PYTHON not found" >&2; exit 3; }
if [[ -z "${MLP2RTL_VENV_PINS:-}" ]]; then
    command -v g++ >/dev/null || { echo "setup.sh: g++ not found (hls4ml's C simulation needs it)" >&2; exit 3; }
fi

echo "setup.sh: creating $VENV (${PINS[*]})" >&2
rm -rf "$VENV"
mkdir -p "$(dirname "$VENV")"
if ! "$PYTHON" -m venv "$VENV" >&2; then
    # Debian's python3 keeps venv in a package of its own
    if [[ "$(id -u)" == 0 ]] && command -v apt-get >/dev/null; then
        echo "setup.sh: installing python3-venv" >&2
        rm -rf "$VENV"
        apt-get update -qq >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >&2
        "$PYTHON" -m venv "$VENV" >&2
    else
        echo "setup.sh: $PYTHON cannot make a venv (on Debian: apt-get install python3-venv)" >&2
        exit 3
    fi
fi
"$VENV/bin/python" -m pip install --quiet --upgrade pip >&2
"$VENV/bin/python" -m pip install --quiet "${PINS[@]}" >&2
KERAS_BACKEND=jax "$VENV/bin/python" -c "import $IMPORTS" >&2
echo "$STAMP_TEXT" > "$STAMP"
echo "$VENV/bin/python"
