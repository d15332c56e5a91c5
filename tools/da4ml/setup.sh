#!/usr/bin/env bash
# Create (once) the Python virtual environment da4ml runs in, for tools/bench-cmvm.
#   tools/da4ml/setup.sh        prints the venv's python on its last line
# The venv lives at ${MLP2RTL_DA4ML_VENV:-$HOME/.cache/mlp2rtl/da4ml-venv}.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
MLP2RTL_PEER_VENV="${MLP2RTL_DA4ML_VENV:-$HOME/.cache/mlp2rtl/da4ml-venv}" \
MLP2RTL_VENV_PINS="da4ml==0.6.0 numpy==2.4.6" \
MLP2RTL_VENV_IMPORTS="da4ml.cmvm, da4ml.codegen.rtl.rtl_model, numpy" \
    exec "$here/../hls4ml_peer/setup.sh"
