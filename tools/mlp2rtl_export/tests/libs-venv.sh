#!/usr/bin/env bash
# Create (once) a venv with the real training libraries the exporter's fixtures and heavy
# tests use, and print its python on the last line:
#   tools/mlp2rtl_export/tests/libs-venv.sh keras    qkeras-v3 on Keras 3 / JAX (pulls tensorflow)
#   tools/mlp2rtl_export/tests/libs-venv.sh torch    torch + Brevitas + qonnx (~6 GB with CUDA wheels)
#   tools/mlp2rtl_export/tests/libs-venv.sh qkeras-tf  classic qkeras 0.9.0 on tensorflow 2.15
#   tools/mlp2rtl_export/tests/libs-venv.sh hgq2     HGQ2 0.2.0 on Keras 3 / JAX
#   tools/mlp2rtl_export/tests/libs-venv.sh hgq2-hls4ml  HGQ2 0.2.0 and hls4ml 1.3.0 together
#                                                    (tools/hls4ml_peer/hgq2_peer.py)
# The venvs live under ${MLP2RTL_LIBS_VENVS:-$HOME/.cache/mlp2rtl-libs}; they are rebuilt when
# the pins below change (tools/hls4ml_peer/setup.sh does the work).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
base="${MLP2RTL_LIBS_VENVS:-$HOME/.cache/mlp2rtl-libs}"
case "${1:-}" in
    keras)
        dir=keras3
        pins="keras==3.15.1 jax[cpu]==0.10.2 qkeras-v3==1.3.0 h5py==3.14.0 numpy==2.4.6"
        imports="keras, qkeras, h5py, numpy" ;;
    torch)
        dir=torch
        pins="torch==2.16.0 brevitas==0.13.4 qonnx==1.0.0 onnx==1.24.0 onnxoptimizer==0.4.2 onnxruntime==1.32.0 numpy==2.4.6"
        imports="torch, brevitas, qonnx, onnx, onnxoptimizer, numpy" ;;
    qkeras-tf)
        dir=qkeras-tf
        pins="qkeras==0.9.0 tensorflow==2.15.1 tensorflow-model-optimization==0.7.5 pyparsing==3.1.2 h5py==3.11.0 numpy==1.26.4"
        imports="qkeras, tensorflow, h5py, numpy" ;;
    hgq2)
        # a venv of its own: hgq2 installs a top-level qkeras package of its own
        dir=hgq2
        pins="hgq2==0.2.0 quantizers==1.2.2 keras==3.15.1 jax[cpu]==0.10.2 h5py==3.14.0 numpy==2.4.6"
        imports="hgq, keras, h5py, numpy" ;;
    hgq2-hls4ml)
        # hls4ml's own requirements (pyDigitalWaveTools, PyYAML) come with it
        dir=hgq2-hls4ml
        pins="hgq2==0.2.0 quantizers==1.2.2 hls4ml==1.3.0 keras==3.15.1 jax[cpu]==0.10.2 h5py==3.14.0 numpy==2.4.6 pydigitalwavetools==1.1 pyyaml==6.0.5"
        imports="hgq, hls4ml, keras, h5py, numpy" ;;
    *) echo "usage: libs-venv.sh keras|torch|qkeras-tf|hgq2|hgq2-hls4ml" >&2; exit 2 ;;
esac
MLP2RTL_PEER_VENV="$base/$dir" MLP2RTL_VENV_PINS="$pins" MLP2RTL_VENV_IMPORTS="$imports" \
    exec "$here/../../hls4ml_peer/setup.sh"
