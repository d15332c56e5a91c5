"""Regenerate the fixtures under tests/fixtures with the real training libraries.

    tools/mlp2rtl_export/tests/make_fixtures.sh      (makes the venvs, runs this in each)
    python make_fixtures.py keras                    (in a venv with the KERAS pins below)
    python make_fixtures.py keras-tf                 (classic qkeras 0.9.0: QKERAS_TF_PINS)
    python make_fixtures.py qkeras-jet-softmax       (qkeras-v3: the jet classifier with a softmax)
    python make_fixtures.py hgq2                     (HGQ2_PINS; a venv of its own)
    python make_fixtures.py torch                    (in a venv with the TORCH pins below)
    python make_fixtures.py hls4ml-softmax           (hls4ml 1.3.0's templates and g++)

Each fixture is a small model saved by the library itself and a JSON file with fixed
inputs and the library's own outputs on them (model.predict, the torch/Brevitas
forward pass, qonnx's execution); tests/test_fixtures.py exports the saved files and
compares `mlp2rtl sim` on the exported model with those outputs, bit for bit, without
the libraries installed.  Values are written as float.hex() strings so that the
recorded outputs are read back exactly.  The models are trained for a few steps on
random data with fixed seeds: the point is the arithmetic, not the accuracy.
"""

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
FIX = os.path.join(HERE, "fixtures")

KERAS_PINS = {"keras": "3.15.1", "jax": "0.10.2", "qkeras-v3": "1.3.0", "h5py": "3.14.0",
              "numpy": "2.4.6"}
QKERAS_TF_PINS = {"qkeras": "0.9.0", "tensorflow": "2.15.1",
                  "tensorflow-model-optimization": "0.7.5", "h5py": "3.11.0", "numpy": "1.26.4"}
HGQ2_PINS = {"hgq2": "0.2.0", "quantizers": "1.2.2", "keras": "3.15.1", "h5py": "3.14.0",
             "numpy": "2.4.6"}
TORCH_PINS = {"torch": "2.16.0", "brevitas": "0.13.4", "qonnx": "1.0.0", "onnx": "1.24.0",
              "onnxoptimizer": "0.4.2", "numpy": "2.4.6"}


def check_pins(pins):
    from importlib.metadata import version
    bad = []
    for pkg, want in pins.items():
        try:
            got = version(pkg)
        except Exception:
            got = None
        if got is None or got.split("+")[0] != want:
            bad.append("%s %s (want %s)" % (pkg, got, want))
    if bad:
        sys.exit("make_fixtures.py: wrong versions: " + ", ".join(bad))


def hexes(a):
    import numpy as np
    a = np.asarray(a, dtype=np.float64)
    return [[float(v).hex() for v in row] for row in a.tolist()]


def write_json(path, obj):
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        json.dump(obj, fh, indent=1)
        fh.write("\n")


def grid_inputs(rng, n, width, bits, integer):
    """n x width inputs on the grid of ap_fixed<bits, integer+1> (QKeras quantized_bits)."""
    frac = bits - 1 - integer
    codes = rng.integers(-(1 << (bits - 1)), 1 << (bits - 1), size=(n, width))
    return (codes / float(1 << frac)).astype("float32")


# --------------------------------------------------------------------------
# QKeras (qkeras-v3 on Keras 3 / JAX)
# --------------------------------------------------------------------------

def qkeras_models(jet=False):
    """The QKeras models of the fixtures (and, with jet, a jet-tagging-sized one for
    tools/test-heavy): {name: (model, (input bits, input integer bits))}."""
    import keras
    from qkeras import QActivation, QDense, quantized_bits, quantized_relu, quantized_sigmoid
    from qkeras import quantized_tanh
    models = {}
    # the default kernel quantizer (alpha=None becomes 'auto_po2' in QDense), a relu, a
    # QDense without bias quantizer, quantized_tanh with the real tanh
    models["po2_tanh"] = (keras.Sequential([
        keras.Input((4,)),
        QActivation(quantized_bits(8, 3, alpha=1), name="inq"),
        QDense(8, kernel_quantizer=quantized_bits(8, 0),
               bias_quantizer=quantized_bits(8, 3, alpha=1), name="d1"),
        QActivation(quantized_relu(8, 3), name="a1"),
        QDense(4, kernel_quantizer=quantized_bits(6, 0), name="d2"),
        QActivation(quantized_tanh(8, use_real_tanh=True), name="a2"),
        QDense(2, kernel_quantizer=quantized_bits(8, 1, alpha=1),
               bias_quantizer=quantized_bits(8, 1, alpha=1), name="d3"),
    ]), (8, 3))
    # explicit auto_po2 with an integer part, the real sigmoid, alpha=1 elsewhere
    models["po2_sigmoid"] = (keras.Sequential([
        keras.Input((6,)),
        QActivation(quantized_bits(10, 2, alpha=1), name="inq"),
        QDense(8, kernel_quantizer=quantized_bits(8, 1, alpha="auto_po2"),
               bias_quantizer=quantized_bits(10, 3, alpha=1), name="d1"),
        QActivation(quantized_sigmoid(8, use_real_sigmoid=True), name="a1"),
        QDense(3, kernel_quantizer=quantized_bits(8, 0, alpha=1),
               bias_quantizer=quantized_bits(8, 2, alpha=1), name="d2"),
        QActivation(quantized_bits(12, 3, alpha=1), name="outq"),
    ]), (10, 2))
    if jet:
        models["jet"] = (keras.Sequential([
            keras.Input((16,)),
            QActivation(quantized_bits(12, 5, alpha=1), name="inq"),
            QDense(64, kernel_quantizer=quantized_bits(6, 0),
                   bias_quantizer=quantized_bits(6, 0, alpha=1), name="d1"),
            QActivation(quantized_relu(6, 2), name="a1"),
            QDense(32, kernel_quantizer=quantized_bits(6, 0),
                   bias_quantizer=quantized_bits(6, 0, alpha=1), name="d2"),
            QActivation(quantized_relu(6, 2), name="a2"),
            QDense(32, kernel_quantizer=quantized_bits(6, 0),
                   bias_quantizer=quantized_bits(6, 0, alpha=1), name="d3"),
            QActivation(quantized_relu(6, 2), name="a3"),
            QDense(5, kernel_quantizer=quantized_bits(6, 0),
                   bias_quantizer=quantized_bits(6, 0, alpha=1), name="d4"),
        ]), (12, 5))
    return models


def train_keras(m, rng, steps=3):
    import keras
    n_in, n_out = m.input_shape[-1], m.output_shape[-1]
    m.compile(optimizer=keras.optimizers.Adam(0.01), loss="mse")
    x = rng.normal(size=(256, n_in)).astype("float32")
    y = rng.normal(size=(256, n_out)).astype("float32")
    m.fit(x, y, epochs=steps, batch_size=32, verbose=0)
    # an uncompiled copy: saved files hold no optimizer state
    c = keras.models.clone_model(m)
    c.set_weights(m.get_weights())
    return c


def make_keras(classic=False):
    os.environ.setdefault("KERAS_BACKEND", "jax")
    check_pins(QKERAS_TF_PINS if classic else KERAS_PINS)
    import numpy as np
    import keras
    from importlib.metadata import version
    out = os.path.join(FIX, "qkeras_tf" if classic else "qkeras_v3")
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(0)
    keras.utils.set_random_seed(0)

    models = qkeras_models()
    for name, (m, (ibits, iint)) in models.items():
        n_in = m.input_shape[-1]
        m = train_keras(m, rng)
        if not classic:
            m.save(os.path.join(out, name + ".keras"))
        m.save(os.path.join(out, name + ".h5"))
        x = grid_inputs(rng, 64, n_in, ibits, iint)
        y = m.predict(x, verbose=0)
        write_json(os.path.join(out, name + ".io.json"), {
            "library": ("qkeras %s, tensorflow %s" % (version("qkeras"), version("tensorflow"))
                        if classic else "qkeras-v3 %s, keras %s (jax)"
                        % (version("qkeras-v3"), keras.__version__)),
            "how": "model.predict(inputs)",
            "inputs": hexes(x), "outputs": hexes(y)})
        print("wrote", name)


def make_qkeras_jet_softmax():
    """fixtures/qkeras_v3/jet_softmax.{keras,h5}: the jet-tagging-shaped 16-64-32-32-5 QKeras
    classifier (6-bit weights and relus) ending in Activation('softmax'), trained briefly as a
    classifier; jet_softmax.io.json holds inputs on the input grid and the model's logits (the
    output of d4, what the fixed-point softmax reads) from model.predict of the part before it."""
    os.environ.setdefault("KERAS_BACKEND", "jax")
    check_pins(KERAS_PINS)
    import numpy as np
    import keras
    from importlib.metadata import version
    out = os.path.join(FIX, "qkeras_v3")
    rng = np.random.default_rng(5)
    keras.utils.set_random_seed(5)
    base, (ibits, iint) = qkeras_models(jet=True)["jet"]
    m = keras.Sequential(base.layers + [keras.layers.Activation("softmax", name="prob")])
    m.compile(optimizer=keras.optimizers.Adam(0.01), loss="categorical_crossentropy")
    x = rng.normal(size=(512, 16)).astype("float32")
    # a class by a random linear rule, so that training moves the logits apart
    y = keras.utils.to_categorical(np.argmax(x @ rng.normal(size=(16, 5)), axis=1), 5)
    m.fit(x, y, epochs=4, batch_size=32, verbose=0)
    c = keras.models.clone_model(m)
    c.set_weights(m.get_weights())
    c.save(os.path.join(out, "jet_softmax.keras"))
    c.save(os.path.join(out, "jet_softmax.h5"))
    logits = keras.Model(c.inputs, c.get_layer("d4").output)
    xg = grid_inputs(rng, 64, 16, ibits, iint)
    write_json(os.path.join(out, "jet_softmax.io.json"), {
        "library": "qkeras-v3 %s, keras %s (jax)" % (version("qkeras-v3"), keras.__version__),
        "how": "the logits: model.predict of the layers before the softmax (d4's output)",
        "inputs": hexes(xg), "outputs": hexes(logits.predict(xg, verbose=0))})
    print("wrote jet_softmax")


def hgq2_models():
    """The HGQ2 models of the fixtures and of tools/test-heavy: {name: model}.

    jet: the jet-tagging shape 16-64-32-32-5, relu, logits out, HGQ2's default quantizers
    (per-element kif inputs RND/WRAP, per-weight kbi weights RND/SAT_SYM, kbi biases);
    small: 7-32-32-1 with other modes (kif weights, an input quantizer TRN/SAT, a
    QEinsumDense, a QUnaryFunctionLUT relu with its table quantizer, an output quantizer
    RND_CONV/SAT_SYM on the last layer)."""
    import keras
    from hgq.config import QuantizerConfig
    from hgq.layers import QDense, QEinsumDense, QUnaryFunctionLUT, Quantizer
    models = {}
    models["jet"] = keras.Sequential([
        keras.Input((16,)),
        QDense(64, activation="relu", beta0=1e-5, name="d1"),
        QDense(32, activation="relu", beta0=1e-5, name="d2"),
        QDense(32, activation="relu", beta0=1e-5, name="d3"),
        QDense(5, beta0=1e-5, name="d4"),
    ])
    models["small"] = keras.Sequential([
        keras.Input((7,)),
        QDense(32, activation="relu", name="d1",
               iq_conf=QuantizerConfig("kif", "datalane", round_mode="TRN", overflow_mode="SAT",
                                       i0=3, f0=5),
               kq_conf=QuantizerConfig("kif", "weight", i0=1, f0=5)),
        QEinsumDense("bi,ij->bj", 32, bias_axes="j", name="e2"),
        QUnaryFunctionLUT("relu", name="a2"),
        QDense(1, name="d3", enable_oq=True,
               oq_conf=QuantizerConfig("kif", "datalane", round_mode="RND_CONV",
                                       overflow_mode="SAT_SYM", i0=3, f0=6)),
    ])
    # a Quantizer layer for the input and a QUnaryFunctionLUT relu before the first dense
    # layer (whose own input quantizer is then a third cast)
    models["lead"] = keras.Sequential([
        keras.Input((5,)),
        Quantizer(QuantizerConfig("kif", "datalane", overflow_mode="SAT", i0=2, f0=4),
                  name="qin"),
        QUnaryFunctionLUT("relu", name="a0"),
        QDense(4, activation="relu", name="d1"),
        QDense(2, name="d2"),
    ])
    # saved as .keras and as Keras 3 .h5 (where 'hgq>QDense' is the layers' only mark)
    models["tiny"] = keras.Sequential([
        keras.Input((3,)),
        QDense(4, activation="relu", name="d1"),
        QDense(2, name="d2"),
    ])
    return models


def deflate_keras(path):
    """The .keras archive with its members compressed (Keras stores them uncompressed;
    Keras and the exporter read both): the same files, a fifth of the size."""
    import zipfile
    with zipfile.ZipFile(path) as zi:
        members = [(info, zi.read(info.filename)) for info in zi.infolist()]
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as zo:
        for info, data in members:
            zo.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED, compresslevel=9)


def train_hgq2(m, rng, epochs=4):
    """A few epochs on random data (the bit widths move with the ebops term), HGQ2's
    trace_minmax on the training inputs (the integer bits and signs of the WRAP quantizers
    from the values seen, as before a deployment), then an uncompiled copy: saved files
    hold no optimizer state."""
    import numpy as np
    import keras
    n_in, n_out = m.input_shape[-1], m.output_shape[-1]
    m.compile(optimizer=keras.optimizers.Adam(0.005), loss="mse")
    x = rng.normal(scale=2.0, size=(512, n_in)).astype("float32")
    y = np.tanh(x[:, :n_out] - 0.5 * x[:, -n_out:]).astype("float32")
    m.fit(x, y, epochs=epochs, batch_size=32, verbose=0)
    from hgq.utils import trace_minmax
    trace_minmax(m, x)
    c = keras.models.clone_model(m)
    c.set_weights(m.get_weights())
    return c


def prune_some(m):
    """Zero bit widths on a few elements, as HGQ2's bit-width regularization leaves them on
    longer training: an input element, a hidden element and some weights of each layer."""
    import numpy as np
    layers = [L for L in m.layers if hasattr(L, "kq")]
    for n, L in enumerate(layers):
        q = L.iq.quantizer
        if n < 2:
            # kif: k + i + f <= 0 is a constant-zero element
            k = np.array(q._k.numpy())
            f = np.array(q._f.numpy())
            i = np.array(q._i.numpy())
            e = 3 if n == 0 else 5
            k[..., e] = 0
            f[..., e] = -np.round(i[..., e])
            q._k.assign(k)
            q._f.assign(f)
        kq = L.kq.quantizer
        name = "_b" if hasattr(kq, "_b") else "_f"
        v = np.array(getattr(kq, name).numpy())
        flat = v.reshape(-1)
        flat[::7] = 0.0 if name == "_b" else -30.0  # every 7th weight: 0 bits
        getattr(kq, name).assign(v)


def decimal_csv(path, a):
    from fractions import Fraction
    sys.path.insert(0, os.path.dirname(HERE))
    from mlp2rtl_export.core import exact_decimal
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        for row in a.tolist():
            fh.write(",".join(exact_decimal(Fraction(float(v))) for v in row) + "\n")


def hgq2_io(m, rng, n):
    """n inputs through the first layer's own input quantizer (or the first layer, a
    Quantizer), so they are exact in the exported input formats, and model.predict on them."""
    import numpy as np
    first = m.layers[0]
    q = first if type(first).__name__ == "Quantizer" else first.iq
    x = rng.normal(scale=2.0, size=(n, m.input_shape[-1])).astype("float32")
    xq = np.asarray(q(x, training=False), dtype=np.float32)
    y = m.predict(xq, verbose=0)
    return xq, y


def make_hgq2():
    """HGQ2 models as .keras (and the tiny one also as Keras 3 .h5, whose layer classes are
    written 'hgq>QDense'), quantized inputs and model.predict on them as exact decimal CSV."""
    os.environ.setdefault("KERAS_BACKEND", "jax")
    check_pins(HGQ2_PINS)
    import numpy as np
    import keras
    out = os.path.join(FIX, "hgq2")
    os.makedirs(out, exist_ok=True)
    keras.utils.set_random_seed(0)
    rng = np.random.default_rng(3)
    for name, m in hgq2_models().items():
        m = train_hgq2(m, rng)
        if name in ("jet", "small"):
            prune_some(m)
        m.save(os.path.join(out, name + ".keras"))
        deflate_keras(os.path.join(out, name + ".keras"))
        if name == "tiny":
            m.save(os.path.join(out, name + ".h5"))
        x, y = hgq2_io(m, rng, 64)
        decimal_csv(os.path.join(out, name + ".inputs.csv"), x)
        decimal_csv(os.path.join(out, name + ".outputs.csv"), y)
        print("wrote hgq2", name)


# --------------------------------------------------------------------------
# PyTorch, Brevitas, QONNX
# --------------------------------------------------------------------------

def brevitas_models():
    """The Brevitas models of the fixtures (also used by tools/test-heavy)."""
    import torch.nn as nn
    import brevitas.nn as qnn
    from brevitas.quant.fixed_point import (Int8ActPerTensorFixedPoint,
                                            Int8WeightPerChannelFixedPoint,
                                            Int8WeightPerTensorFixedPoint,
                                            Uint8ActPerTensorFixedPoint)
    from brevitas.quant.scaled_int import Int16Bias, Int8WeightPerTensorFloat
    po2 = nn.Sequential(
        qnn.QuantIdentity(act_quant=Int8ActPerTensorFixedPoint, return_quant_tensor=True),
        qnn.QuantLinear(4, 8, bias=True, weight_quant=Int8WeightPerChannelFixedPoint,
                        bias_quant=Int16Bias, return_quant_tensor=True),
        qnn.QuantReLU(act_quant=Uint8ActPerTensorFixedPoint, return_quant_tensor=True),
        qnn.QuantLinear(8, 8, bias=True, weight_quant=Int8WeightPerTensorFixedPoint,
                        bias_quant=Int16Bias, return_quant_tensor=True),
        qnn.QuantTanh(act_quant=Int8ActPerTensorFixedPoint, return_quant_tensor=True),
        qnn.QuantLinear(8, 2, bias=True, weight_quant=Int8WeightPerTensorFixedPoint,
                        bias_quant=Int16Bias, output_quant=Int8ActPerTensorFixedPoint,
                        return_quant_tensor=False))
    floats = nn.Sequential(
        qnn.QuantIdentity(act_quant=Int8ActPerTensorFixedPoint, return_quant_tensor=True),
        qnn.QuantLinear(4, 2, bias=False, weight_quant=Int8WeightPerTensorFloat))
    return {"brevitas_po2": po2, "brevitas_float_scale": floats}


def make_torch():
    check_pins(TORCH_PINS)
    import warnings
    warnings.simplefilter("ignore")
    import numpy as np
    import torch
    from brevitas.export import export_qonnx
    from qonnx.core.modelwrapper import ModelWrapper
    from qonnx.core.onnx_exec import execute_onnx
    import brevitas
    from importlib.metadata import version
    sys.path.insert(0, HERE)
    import torch_modules as tm
    tout = os.path.join(FIX, "torch")
    os.makedirs(tout, exist_ok=True)
    torch.manual_seed(0)
    rng = np.random.default_rng(2)
    from torch.jit._script import script
    from torch.jit._trace import trace
    for name, m, how in (("reused_tanh_script", tm.ReusedTanh(), "script"),
                         ("functional_relu_trace", tm.FunctionalRelu(), "trace")):
        m.eval()
        x = rng.normal(scale=2.0, size=(64, 4)).astype("float32")
        sm = script(m) if how == "script" else trace(m, torch.from_numpy(x[:2]))
        sm.save(os.path.join(tout, name + ".pt"))
        with torch.no_grad():
            y = m(torch.from_numpy(x)).numpy()
        write_json(os.path.join(tout, name + ".io.json"), {
            "library": "torch %s" % torch.__version__.split("+")[0],
            "how": "torch.jit.%s(module).save(); outputs: the module's forward" % how,
            "inputs": hexes(x), "outputs": hexes(y)})
        print("wrote", name)
    out = os.path.join(FIX, "brevitas")
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(0)
    rng = np.random.default_rng(1)
    for name, m in brevitas_models().items():
        n_in = m[1].in_features
        # calibrate the activation scales, then a few training steps
        opt = torch.optim.Adam(m.parameters(), lr=0.01)
        m.train()
        for _ in range(20):
            x = torch.randn(64, n_in)
            loss = (m(x) - torch.randn(64, m[-1].out_features)).pow(2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        m.eval()
        path = os.path.join(out, name + ".onnx")
        export_qonnx(m, torch.randn(1, n_in), export_path=path)
        import onnx
        if not any(t.data_location == 1 for t in
                   onnx.load(path, load_external_data=False).graph.initializer) \
                and os.path.exists(path + ".data"):
            os.unlink(path + ".data")  # written by the exporter, referenced by nothing
        x = rng.normal(scale=2.0, size=(64, n_in)).astype("float32")
        with torch.no_grad():
            y = m(torch.from_numpy(x)).numpy()
        mw = ModelWrapper(path)
        iname = mw.graph.input[0].name
        oname = mw.graph.output[0].name
        yq = np.concatenate([execute_onnx(mw, {iname: x[i:i + 1]})[oname]
                             for i in range(len(x))])
        if name == "brevitas_po2":
            # the same graph with MatMul + Add (qonnx's GemmToMatMul), as qonnx executes it
            from qonnx.transformation.gemm_to_matmul import GemmToMatMul
            mm = ModelWrapper(path).transform(GemmToMatMul())
            mpath = os.path.join(out, name + "_matmul.onnx")
            mm.save(mpath)
            mw2 = ModelWrapper(mpath)
            ym = np.concatenate([execute_onnx(mw2, {iname: x[i:i + 1]})[oname]
                                 for i in range(len(x))])
            write_json(os.path.join(out, name + "_matmul.io.json"), {
                "library": "qonnx %s (GemmToMatMul on %s.onnx)" % (version("qonnx"), name),
                "how": "outputs: qonnx.core.onnx_exec.execute_onnx on the .onnx file",
                "inputs": hexes(x), "outputs": hexes(ym)})
        write_json(os.path.join(out, name + ".io.json"), {
            "library": "brevitas %s, torch %s, qonnx %s" % (
                brevitas.__version__, torch.__version__.split("+")[0], version("qonnx")),
            "how": "inputs: float; outputs: the Brevitas module's forward (eval); "
                   "qonnx_outputs: qonnx.core.onnx_exec.execute_onnx on the .onnx file",
            "inputs": hexes(x), "outputs": hexes(y), "qonnx_outputs": hexes(yq)})
        print("wrote", name)


# --------------------------------------------------------------------------
# hls4ml's softmax (nnet::softmax_stable / softmax_latency), compiled with g++
# --------------------------------------------------------------------------

HLS4ML_PINS = {"hls4ml": "1.3.0", "numpy": "2.4.6"}

# (name, input format, n, the model layer's softmax fields)
SOFTMAX_CASES = (
    ("stable_default", "ap_fixed<16,6>", 5, {"quant": "ap_fixed<16,6>"}),
    ("latency_default", "ap_fixed<16,6>", 5, {"quant": "ap_fixed<16,6>",
                                              "implementation": "latency"}),
    ("stable_small", "ap_fixed<12,5>", 3, {"quant": "ap_ufixed<8,0,AP_RND,AP_SAT>",
                                           "table_size": 256}),
    ("latency_unsigned", "ap_ufixed<8,3>", 7, {"quant": "ap_fixed<10,2,AP_RND_CONV,AP_SAT>",
                                               "implementation": "latency"}),
    ("stable_scaled", "ap_fixed<10,4>", 6, {
        "quant": "ap_fixed<16,6>", "exp_scale": 0.5, "exp_table_size": 512,
        "inv_table_size": 128, "exp_table_quant": "ap_fixed<16,6,AP_RND,AP_SAT>",
        "inv_table_quant": "ap_fixed<14,4,AP_RND_CONV,AP_SAT>",
        "accum_quant": "ap_fixed<14,5,AP_TRN,AP_SAT>",
        "inv_inp_quant": "ap_ufixed<12,5,AP_RND,AP_SAT>",
        "inp_norm_quant": "ap_ufixed<9,4,AP_RND,AP_SAT>"}),
    ("stable_wide", "ap_fixed<20,8>", 10, {"quant": "ap_fixed<18,2,AP_RND,AP_SAT>"}),
)



def _fmt_parts(text):
    import re
    m = re.match(r"^(ap_u?fixed)<(\d+),(-?\d+)", text)
    return m.group(1) == "ap_fixed", int(m.group(2)), int(m.group(3))


def make_hls4ml_softmax():
    """Each case's softmax on random input codes (and the extremes) through hls4ml's own
    nnet_activation.h, compiled with g++ (C simulation): fixtures/softmax/hls4ml.json."""
    import random
    import subprocess
    import tempfile
    import hls4ml
    check_pins(HLS4ML_PINS)
    tdir = os.path.join(os.path.dirname(hls4ml.__file__), "templates", "vivado")
    default = "ap_fixed<18,8,AP_RND,AP_SAT>"
    rng = random.Random(7)
    cases = []
    for name, xfmt, n, layer in SOFTMAX_CASES:
        signed, W, I = _fmt_parts(xfmt)
        s = 1 if signed else 0
        impl = layer.get("implementation", "stable")
        norm = layer.get("inp_norm_quant", "ap_ufixed<%d,%d>" % (W - s, I - s))
        inv_inp = layer.get("inv_inp_quant", default)
        size = layer.get("table_size", 1024)
        p_bits = _fmt_parts(norm)[1] if impl == "stable" else W
        n_e = layer.get("exp_table_size", min(size, 1 << p_bits))
        n_v = layer.get("inv_table_size", min(size, 1 << _fmt_parts(inv_inp)[1]))
        lo, hi = (-(1 << (W - 1)), (1 << (W - 1)) - 1) if signed else (0, (1 << W) - 1)
        rows = [[lo] * n, [hi] * n, [0] * n, [lo] + [hi] * (n - 1), [hi] + [lo] * (n - 1)]
        rows += [[rng.randint(lo, hi) for _ in range(n)] for _ in range(59)]
        # values near each other, where the tables' steps matter
        rows += [[c + rng.randint(-40, 40) for _ in range(n)]
                 for c in (rng.randint(lo + 40, hi - 40) for _ in range(64))]
        src = """#include <cstdio>
#include "nnet_utils/nnet_activation.h"
typedef %(x)s data_t;
typedef %(r)s res_t;
struct cfg : nnet::activ_config {
    static const unsigned n_in = %(n)d;
    static const unsigned n_slice = %(n)d;
    static const unsigned n_outer = 1;
    static const unsigned n_inner = 1;
    static const unsigned parallelization_factor = -1;
    static const unsigned exp_table_size = %(ne)d;
    static const unsigned inv_table_size = %(nv)d;
    static const unsigned io_type = nnet::io_parallel;
    static const unsigned reuse_factor = 1;
    static const unsigned axis = -1;
    static const nnet::softmax_implementation implementation =
        nnet::softmax_implementation::%(impl)s;
    static constexpr float exp_scale = %(scale)r;
    typedef %(e)s exp_table_t;
    typedef %(i)s inv_table_t;
    typedef %(a)s accum_t;
    typedef %(v)s inv_inp_t;
    typedef %(d)s inp_norm_t;
};
int main() {
    long long code;
    data_t x[%(n)d];
    res_t y[%(n)d];
    while (true) {
        for (int k = 0; k < %(n)d; k++) {
            if (scanf("%%lld", &code) != 1) return 0;
            x[k].range(%(w1)d, 0) = code;
        }
        nnet::softmax<data_t, res_t, cfg>(x, y);
        for (int k = 0; k < %(n)d; k++) printf("%%a%%c", y[k].to_double(), k + 1 < %(n)d ? ' ' : '\\n');
    }
}
""" % {"x": xfmt, "r": layer["quant"], "n": n, "ne": n_e, "nv": n_v, "impl": impl,
           "scale": float(layer.get("exp_scale", 1.0)),
           "e": layer.get("exp_table_quant", default), "i": layer.get("inv_table_quant", default),
           "a": layer.get("accum_quant", default), "v": inv_inp, "d": norm, "w1": W - 1}
        with tempfile.TemporaryDirectory() as d:
            cpp = os.path.join(d, "sm.cpp")
            with open(cpp, "w") as fh:
                fh.write(src)
            exe = os.path.join(d, "sm")
            subprocess.run(["g++", "-O1", "-std=c++14", "-I", tdir, "-I",
                            os.path.join(tdir, "ap_types"), cpp, "-o", exe], check=True)
            out = subprocess.run([exe], input="\n".join(" ".join(str(c) for c in r)
                                                         for r in rows) + "\n",
                                 capture_output=True, text=True, check=True).stdout
        ys = [[float.fromhex(v).hex() for v in line.split()] for line in out.splitlines()]
        frac = W - I
        xs = [[(float(c) / (1 << frac) if frac >= 0 else float(c) * (1 << -frac)).hex()
               for c in r] for r in rows]
        cases.append({"name": name, "input": xfmt, "layer": dict(layer, type="softmax",
                                                                 name="prob"),
                      "inputs": xs, "outputs": ys})
    os.makedirs(os.path.join(FIX, "softmax"), exist_ok=True)
    write_json(os.path.join(FIX, "softmax", "hls4ml.json"), {
        "library": {"hls4ml": hls4ml.__version__, "compiler": subprocess.run(
            ["g++", "--version"], capture_output=True, text=True).stdout.splitlines()[0]},
        "how": "nnet::softmax of hls4ml's templates/vivado/nnet_utils/nnet_activation.h, "
               "io_parallel, compiled with g++ and run on the input codes (C simulation); "
               "exp/inv table sizes and inp_norm_t as the model format's defaults give them",
        "cases": cases})
    print("wrote softmax/hls4ml.json")


def main(argv):
    what = argv[1:] or ["keras", "torch"]
    for w in what:
        if w == "keras":
            make_keras()
        elif w == "keras-tf":
            make_keras(classic=True)
        elif w == "hgq2":
            make_hgq2()
        elif w == "torch":
            make_torch()
        elif w == "hls4ml-softmax":
            make_hls4ml_softmax()
        elif w == "qkeras-jet-softmax":
            make_qkeras_jet_softmax()
        else:
            sys.exit("usage: make_fixtures.py [keras] [keras-tf] [hgq2] [torch] "
                     "[hls4ml-softmax] [qkeras-jet-softmax]")


if __name__ == "__main__":
    main(sys.argv)
