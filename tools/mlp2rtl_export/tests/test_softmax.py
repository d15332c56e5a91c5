"""A softmax ending a classifier, from every source kind the exporter reads: the layer it
writes (field by field), the options, the argmax that --softmax-as-argmax puts in its place,
what is refused, and the exporter's own evaluation of the written model against the source
library (the logits before the softmax, and the argmax class: the library's softmax is
float, the model's is hls4ml's fixed-point one).

The tests at the end run `mlp2rtl check` / `mlp2rtl sim` on the exported files: those with
an argmax pass with any mlp2rtl that has the argmax layer; those with a softmax need a
compiler that reads the softmax layer (docs/model-format.md) and fail with one that does not.
"""

import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
import unittest
import zipfile
from fractions import Fraction

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
FIX = os.path.join(HERE, "fixtures")
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from mlp2rtl_export import ExportError, from_file, from_torch  # noqa: E402
from mlp2rtl_export.cli import main  # noqa: E402
from test_export import Linear, ReLU, Sequential, qact, qbits, qdense, write_legacy_h5  # noqa
from test_fixtures import BIN, load_io  # noqa: E402
from test_qonnx import model as onnx_model, node, quant, tensor  # noqa: E402

try:
    import h5py  # noqa: F401
    import numpy as np
except ImportError:  # pragma: no cover
    np = None

try:
    os.environ.setdefault("KERAS_BACKEND", "jax")
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    import keras
except Exception:  # pragma: no cover
    keras = None

SOFTMAX = {"type": "softmax", "name": "fc2_softmax", "quant": "ap_fixed<16,6>"}
ARGMAX = {"type": "argmax", "name": "fc2_argmax"}
# the options of the 8-16-5 classifiers below: every weight, input and logit exact
OPTS = dict(input_quant="Q8.4", weight_quant="Q8.4", last_result_quant="ap_fixed<20,8>")
CLI_OPTS = ["--input-quant", "Q8.4", "--weight-quant", "Q8.4",
            "--last-result-quant", "ap_fixed<20,8>"]


def run_cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def classifier_weights(seed=1):
    """8-16-5 weights on the grid 1/16 in [-0.5, 0.5] (exact in Q8.4), and 64 inputs on the
    grid 1/8 in [-1, 1]: the logits are exact in float32 and in ap_fixed<20,8>."""
    rng = np.random.default_rng(seed)
    w1 = rng.integers(-8, 9, (8, 16)) / 16.0
    b1 = rng.integers(-8, 9, 16) / 16.0
    w2 = rng.integers(-8, 9, (16, 5)) / 16.0
    b2 = rng.integers(-8, 9, 5) / 16.0
    x = rng.integers(-8, 9, (64, 8)) / 8.0
    return w1, b1, w2, b2, x


def float_logits(w1, b1, w2, b2, x):
    return np.maximum(x @ w1 + b1, 0.0) @ w2 + b2


def doc_of(text):
    """The model document with its numbers as exact Fractions (the decimals as written)."""
    return json.loads(text, parse_float=Fraction)


def evaluate(text, x):
    """The exporter's exact evaluation of a model (its text, or its document) on x."""
    from mlp2rtl_export.forward import evaluate as ev
    rows = [[v if isinstance(v, Fraction) else Fraction(float(v)) for v in row] for row in x]
    return ev(doc_of(text) if isinstance(text, str) else text, rows)


def without_last(text):
    """The model document without its last layer (the logits before a softmax)."""
    doc = doc_of(text)
    doc["layers"] = doc["layers"][:-1]
    return doc


def clear_argmax(logits, gap=1e-6):
    """Rows whose largest logit is ahead of the second by more than gap."""
    s = np.sort(logits, axis=-1)
    return s[:, -1] - s[:, -2] > gap


class SoftmaxLayerChecks:
    """Shared checks of an exported classifier ending in a softmax (fc1, fc1_relu, fc2,
    fc2_softmax)."""

    def check_layers(self, text, tail=SOFTMAX):
        L = json.loads(text)["layers"]
        self.assertEqual([(x["type"], x["name"]) for x in L],
                         [("dense", "fc1"), ("relu", "fc1_relu"), ("dense", "fc2"),
                          (tail["type"], tail["name"])])
        self.assertEqual(L[-1], tail)  # no other field
        return L


@unittest.skipIf(keras is None or np is None, "needs keras (jax backend), h5py and numpy")
class KerasSoftmaxTests(unittest.TestCase, SoftmaxLayerChecks):
    """Keras 3 models saved as .keras and .h5: Dense(activation='softmax'),
    Activation('softmax') and the Softmax layer."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.w = classifier_weights()

    def tearDown(self):
        self.tmp.cleanup()

    def save(self, how, ext="keras", extra=()):
        w1, b1, w2, b2, _ = self.w
        layers = [keras.Input((8,)), keras.layers.Dense(16, activation="relu", name="h")]
        if how == "dense":
            layers.append(keras.layers.Dense(5, activation="softmax", name="out"))
        else:
            layers.append(keras.layers.Dense(5, name="out"))
            if how == "activation":
                layers.append(keras.layers.Activation("softmax", name="prob"))
            elif how == "layer":
                layers.append(keras.layers.Softmax(name="prob"))
            elif how == "axis0":
                layers.append(keras.layers.Softmax(axis=0, name="prob"))
        layers += list(extra)
        m = keras.Sequential(layers)
        m.layers[0].set_weights([w1.astype(np.float32), b1.astype(np.float32)])
        m.layers[1].set_weights([w2.astype(np.float32), b2.astype(np.float32)])
        p = os.path.join(self.tmp.name, "%s.%s" % (how, ext))
        m.save(p)
        return p, m

    def test_the_three_spellings_give_the_same_softmax_layer(self):
        texts = []
        for how in ("dense", "activation", "layer"):
            for ext in ("keras", "h5"):
                p, m = self.save(how, ext)
                text = from_file(p, name="k", **OPTS)
                self.check_layers(text)
                texts.append(text)
        self.assertTrue(all(t == texts[0] for t in texts))

    def test_logits_and_class_equal_keras(self):
        # Keras' softmax is float, the model's is hls4ml's fixed-point one: the logits
        # before it are compared bit for bit, the class exactly, the probabilities loosely
        p, m = self.save("activation")
        w1, b1, w2, b2, x = self.w
        text = from_file(p, name="k", **OPTS)
        probs = m.predict(x.astype(np.float32), verbose=0)
        logits = float_logits(w1, b1, w2, b2, x)
        got = evaluate(without_last(text), x)
        self.assertEqual(got, [[Fraction(float(v)) for v in row] for row in logits])
        arg = evaluate(from_file(p, name="k", softmax_as_argmax=True, **OPTS), x)
        clear = clear_argmax(logits)
        self.assertGreater(int(clear.sum()), 50)
        self.assertEqual([r[0] for r, c in zip(arg, clear) if c],
                         [int(v) for v, c in zip(np.argmax(probs, axis=-1), clear) if c])
        fixed = np.array([[float(v) for v in r] for r in evaluate(text, x)])
        self.assertLess(float(np.max(np.abs(fixed - probs))), 0.1)

    def test_options_and_defaults(self):
        p, _ = self.save("dense")
        L = json.loads(from_file(p, name="k", softmax_quant="ap_ufixed<8,0,AP_RND,AP_SAT>",
                                 softmax_implementation="latency", softmax_table_size=256,
                                 **OPTS))["layers"]
        self.assertEqual(L[-1], {"type": "softmax", "name": "fc2_softmax",
                                 "quant": "ap_ufixed<8,0,AP_RND,AP_SAT>",
                                 "implementation": "latency", "table_size": 256})
        # the defaults given explicitly are not written
        L = json.loads(from_file(p, name="k", softmax_implementation="stable",
                                 softmax_table_size=1024, **OPTS))["layers"]
        self.assertEqual(L[-1], SOFTMAX)
        rc, out, err = run_cli([p, "--name", "k", "-o", "-", "--softmax-table-size", "1000"]
                               + CLI_OPTS)
        self.assertEqual(rc, 1)
        self.assertIn("--softmax-table-size: 1000 is not a power of two from 2 to 65536", err)
        rc, out, err = run_cli([p, "--name", "k", "-o", "-", "--softmax-quant", "Q70.6"]
                               + CLI_OPTS)
        self.assertEqual(rc, 1)
        self.assertIn("--softmax-quant", err)

    def test_help_names_the_options(self):
        from mlp2rtl_export.cli import parser
        text = parser().format_help()
        for opt in ("--softmax-quant", "--softmax-implementation", "--softmax-table-size",
                    "--softmax-as-argmax", "ap_fixed<16,6>"):
            self.assertIn(opt, text)

    def test_softmax_as_argmax(self):
        p, _ = self.save("layer")
        rc, out, err = run_cli([p, "--name", "k", "-o", "-", "--softmax-as-argmax"]
                               + CLI_OPTS)
        self.assertEqual(rc, 0, err)
        self.check_layers(out, ARGMAX)
        self.assertIn("note: %s: layer 3 'prob' (Softmax): the softmax is replaced by the "
                      "argmax layer fc2_argmax (--softmax-as-argmax): the output is the class "
                      "index 0..4 (format UQ3.3)" % p, err)
        # without a softmax there is nothing to replace: said, not an error
        p2, _ = self.save("none")
        rc, out, err = run_cli([p2, "--name", "k", "-o", "-", "--softmax-as-argmax"]
                               + CLI_OPTS)
        self.assertEqual(rc, 0, err)
        self.assertEqual(json.loads(out)["layers"][-1]["type"], "dense")
        self.assertIn("--softmax-as-argmax: the network does not end in a softmax", err)

    def test_refusals_name_the_layer(self):
        p, _ = self.save("axis0")
        rc, out, err = run_cli([p, "--name", "k", "-o", "-"] + CLI_OPTS)
        self.assertEqual(rc, 1)
        self.assertIn("layer 3 'prob' (Softmax): Softmax over axis 0: only the last axis", err)
        p, _ = self.save("activation", extra=[keras.layers.Dense(2, name="after")])
        rc, out, err = run_cli([p, "--name", "k", "-o", "-"] + CLI_OPTS)
        self.assertEqual(rc, 1)
        self.assertIn("layer 4 'after' (Dense): comes after the softmax of", err)
        self.assertIn("layer 3 'prob' (Activation)", err)
        self.assertIn("a softmax must end the network", err)
        p, _ = self.save("dense", extra=[keras.layers.Activation("relu", name="r")])
        rc, out, err = run_cli([p, "--name", "k", "-o", "-"] + CLI_OPTS)
        self.assertEqual(rc, 1)
        self.assertIn("layer 3 'r' (Activation): comes after the softmax of", err)
        self.assertIn("layer 2 'out' (Dense)", err)
        self.assertNotIn("Traceback", err)


def edited_keras(src, dst, edit):
    """A copy of the .keras archive src with its config.json edited by edit(cfg)."""
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dst, "w") as zo:
        for info in zi.infolist():
            data = zi.read(info.filename)
            if info.filename == "config.json":
                cfg = json.loads(data)
                edit(cfg)
                data = json.dumps(cfg).encode()
            zo.writestr(info, data)
    return dst


@unittest.skipIf(np is None, "needs h5py and numpy")
class QKerasSoftmaxTests(unittest.TestCase):
    """QKeras: a model saved by qkeras-v3 (the fixture) with a softmax appended to its
    config, and Keras 2 style .h5 files with QActivation('softmax') / QDense(activation=
    'softmax')."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.tmp.cleanup()

    def test_saved_qkeras_model_with_a_softmax(self):
        src = os.path.join(FIX, "qkeras_v3", "po2_tanh.keras")
        x, y, _ = load_io(os.path.join("qkeras_v3", "po2_tanh.io.json"))
        for cls, act, reg in (("Activation", "softmax", None),
                              ("QActivation", "softmax", "qkeras>QActivation")):
            def add(cfg):
                L = {"module": "keras.layers" if reg is None else "qkeras.qlayers",
                     "class_name": cls, "config": {"name": "prob", "trainable": True,
                                                   "activation": act}}
                if reg:
                    L["registered_name"] = reg
                cfg["config"]["layers"].append(L)
            p = edited_keras(src, os.path.join(self.tmp.name, cls + ".keras"), add)
            plain, _ = self.export(src)
            text, err = self.export(p)
            L = json.loads(text)["layers"]
            self.assertEqual(L[-1], {"type": "softmax", "name": "fc3_softmax",
                                     "quant": "ap_fixed<16,6>"})
            self.assertEqual(json.loads(plain)["layers"], L[:-1])
            # the layers before the softmax compute QKeras' recorded logits bit for bit
            self.assertEqual(evaluate(without_last(text), x), y)
            arg, err = self.export(p, "--softmax-as-argmax")
            self.assertEqual(json.loads(arg)["layers"][-1],
                             {"type": "argmax", "name": "fc3_argmax"})
            self.assertIn("UQ1.1", err)
            want = [max(range(len(r)), key=lambda k: (r[k], -k)) for r in y]
            self.assertEqual([r[0] for r in evaluate(arg, x)], want)

    def export(self, src, *args):
        rc, out, err = run_cli([src, "--name", "q", "-o", "-", "--activation-semantics",
                                "source"] + list(args))
        self.assertEqual(rc, 0, err)
        return out, err

    def h5(self, layers):
        w = {"d1": [("kernel", [[0.5] * 4] * 2), ("bias", [0.25] * 4)],
             "d2": [("kernel", [[0.25, -0.5, 1.0]] * 4), ("bias", [0.0] * 3)]}
        p = os.path.join(self.tmp.name, "q.h5")
        write_legacy_h5(p, layers, w)
        return p

    def test_qactivation_and_qdense_softmax(self):
        head = [qact("qin", "quantized_bits(8,3,0,alpha=1)"),
                qdense("d1", 4, qbits(8, 2), qbits(8, 2)), qact("a1", "quantized_relu(6,2)")]
        for tail in ([qdense("d2", 3, qbits(8, 2), qbits(8, 2), activation="softmax")],
                     [qdense("d2", 3, qbits(8, 2), qbits(8, 2)), qact("p", "softmax")]):
            L = json.loads(from_file(self.h5(head + tail), name="q"))["layers"]
            self.assertEqual([(x["type"], x["name"]) for x in L],
                             [("dense", "fc1"), ("relu", "fc1_relu"), ("dense", "fc2"),
                              ("softmax", "fc2_softmax")])
            self.assertEqual(L[-1], {"type": "softmax", "name": "fc2_softmax",
                                     "quant": "ap_fixed<16,6>"})
            A = json.loads(from_file(self.h5(head + tail), name="q", softmax_as_argmax=True,
                                     softmax_quant="UQ8.0"))["layers"]
            self.assertEqual(A[:-1], L[:-1])
            self.assertEqual(A[-1], {"type": "argmax", "name": "fc2_argmax"})
        with self.assertRaises(ExportError) as cm:
            from_file(self.h5(head + [qdense("d2", 3, qbits(8, 2), qbits(8, 2),
                                             activation="softmax"),
                                      qact("a2", "quantized_relu(6,2)")]), name="q")
        self.assertIn("layer 4 'a2' (QActivation): comes after the softmax of", str(cm.exception))


@unittest.skipIf(np is None, "needs h5py and numpy")
class Hgq2SoftmaxTests(unittest.TestCase):
    """An HGQ2 model (the jet fixture, 16-64-32-32-5) ended by a Keras softmax."""

    def test_softmax_after_hgq2_layers(self):
        src = os.path.join(FIX, "hgq2", "jet.keras")
        with tempfile.TemporaryDirectory() as d:
            def add(cfg):
                cfg["config"]["layers"].append(
                    {"module": "keras.layers", "class_name": "Softmax",
                     "config": {"name": "prob", "axis": -1}})
            p = edited_keras(src, os.path.join(d, "jet_softmax.keras"), add)
            rc, plain, err = run_cli([src, "--name", "h", "-o", "-"])
            self.assertEqual(rc, 0, err)
            rc, out, err = run_cli([p, "--name", "h", "-o", "-"])
            L = json.loads(plain)["layers"]
            last = L[-1].get("result_quant", L[-1].get("quant"))
            if isinstance(last, list) and len(set(map(str, last))) > 1:
                # HGQ2's logits have a format per element: the softmax needs one
                self.assertEqual(rc, 1)
                self.assertIn("the softmax fc4_softmax reads fc4's output, which has one "
                              "format per element", err)
                rc, out, err = run_cli([p, "--name", "h", "-o", "-", "--layer",
                                        "fc4:result=ap_fixed<16,6,AP_RND_CONV,AP_SAT>"])
            self.assertEqual(rc, 0, err)
            M = json.loads(out)["layers"]
            self.assertEqual(M[-1], {"type": "softmax", "name": "fc4_softmax",
                                     "quant": "ap_fixed<16,6>"})
            rc, arg, err = run_cli([p, "--name", "h", "-o", "-", "--softmax-as-argmax"])
            self.assertEqual(rc, 0, err)
            self.assertEqual(json.loads(arg)["layers"][-1],
                             {"type": "argmax", "name": "fc4_argmax"})
            self.assertEqual(json.loads(arg)["layers"][:-1], L)
            # the class from the exact logits HGQ2's model.predict gives
            from test_fixtures import load_csv
            x, y = load_csv("hgq2/jet.inputs.csv"), load_csv("hgq2/jet.outputs.csv")
            want = [max(range(len(r)), key=lambda k: (r[k], -k)) for r in y]
            self.assertEqual([r[0] for r in evaluate(arg, x)], want)


def write_float_json(acts):
    """The 2-2-3 plain-JSON dump with the activations acts."""
    d = tempfile.mkdtemp()
    p = os.path.join(d, "w.json")
    with open(p, "w") as fh:
        json.dump({"outputs": ["a", "b", "c"], "layers": [
            {"kernel": [[1.0, 0.5], [0.25, -1.0]], "bias": [0.0, 0.5],
             "activation": acts[0]},
            {"kernel": [[1.0, 0.5, 0.0], [0.25, -1.0, 2.0]], "bias": [0.0, 0.5, 0.0],
             "activation": acts[1]}]}, fh)
    return p


class FloatJsonSoftmaxTests(unittest.TestCase, SoftmaxLayerChecks):
    def test_softmax_activation_of_the_last_layer(self):
        p = write_float_json(["relu", "softmax"])
        text = from_file(p, name="m", input_quant="Q8.4", weight_quant="Q8.4")
        self.check_layers(text)
        self.assertEqual(json.loads(text)["output"], {"names": ["a", "b", "c"]})
        rc, out, err = run_cli([p, "--name", "m", "-o", "-", "--input-quant", "Q8.4",
                                "--weight-quant", "Q8.4", "--softmax-as-argmax"])
        self.assertEqual(rc, 0, err)
        self.check_layers(out, ARGMAX)
        # the class index has one output: the class names are not its name
        self.assertNotIn("output", json.loads(out))
        self.assertIn("the source's 3 output names (a, b, c) are not written", err)
        rc, out, err = run_cli([p, "--name", "m", "-o", "-", "--input-quant", "Q8.4",
                                "--weight-quant", "Q8.4", "--softmax-as-argmax",
                                "--output-names", "cls"])
        self.assertEqual(rc, 0, err)
        self.assertEqual(json.loads(out)["output"], {"names": ["cls"]})

    def test_softmax_before_the_last_layer_is_refused(self):
        p = write_float_json(["softmax", "linear"])
        with self.assertRaises(ExportError) as cm:
            from_file(p, name="m", input_quant="Q8.4", weight_quant="Q8.4")
        self.assertIn("layers[0]: activation 'softmax' on a layer that is not the last",
                      str(cm.exception))


class Softmax:
    def __init__(self, dim=-1):
        self.dim = dim


def torch_net(*tail):
    """A 2-4-5 nn.Sequential stand-in (test_export's duck-typed modules), then tail."""
    return Sequential(Linear([[0.5, 1.0], [-0.25, 0.125], [2.0, 0.0], [1.0, 1.0]],
                             [0.0] * 4), ReLU(),
                      Linear([[1.0, 0.5, -1.0, 0.0], [0.25, 0.0, 1.0, -0.5],
                              [0.0, 0.0, 0.5, 0.5], [-1.0, 1.0, 0.0, 0.25],
                              [0.5, 0.5, 0.5, 0.5]], [0.0, 0.25, 0.0, -0.25, 0.0]), *tail)


class TorchSoftmaxTests(unittest.TestCase, SoftmaxLayerChecks):
    """The duck-typed stand-in for torch.nn of test_export (torch itself: heavy_torch.py)."""

    def net(self, *tail):
        return torch_net(*tail)

    def test_softmax_module(self):
        for dim in (-1, 1, None):
            text = from_torch(self.net(Softmax(dim)), name="t", input_quant="Q8.4",
                              weight_quant="Q8.4")
            self.check_layers(text)
        text = from_torch(self.net(Softmax()), name="t", input_quant="Q8.4",
                          weight_quant="Q8.4", softmax_as_argmax=True)
        self.check_layers(text, ARGMAX)

    def test_refusals(self):
        with self.assertRaises(ExportError) as cm:
            from_torch(self.net(Softmax(0)), name="t", input_quant="Q8.4", weight_quant="Q8.4")
        self.assertIn("[3] Softmax: Softmax(dim=0) over axis 0: only the last axis",
                      str(cm.exception))
        with self.assertRaises(ExportError) as cm:
            from_torch(self.net(Softmax(), Linear([[1.0] * 5], None)), name="t",
                       input_quant="Q8.4", weight_quant="Q8.4")
        self.assertIn("[4] Linear: comes after the softmax of torch module: [3] Softmax",
                      str(cm.exception))


def write_onnx(tail):
    """x -> Quant -> MatMul(quantized 2x3 W) -> Add(b) -> tail, as a QONNX file."""
    qx, ix = quant("x", "xq", 0.25, 8)
    qw, iw = quant("w", "wq", 0.25, 4, narrow=1)
    nodes = [qx, qw, node("MatMul", ["xq", "wq"], ["mm"]), node("Add", ["mm", "b"], ["a"])]
    nodes += tail
    inits = ix + iw + [tensor("w", [2, 3], [0.25, -0.5, 1.0, 0.125, 0.0, 0.5]),
                       tensor("b", [3], [0.5, -0.25, 0.0])]
    d = tempfile.mkdtemp()
    p = os.path.join(d, "m.onnx")
    with open(p, "wb") as fh:
        fh.write(onnx_model(nodes, inits))
    return p


class Tensor:
    """What torch_io reads of a parameter tensor: detach().cpu().double().tolist()."""

    def __init__(self, v):
        self.v = v

    def detach(self):
        return self

    cpu = double = detach

    def tolist(self):
        return self.v


@unittest.skipIf(np is None, "needs numpy")
class TorchChainTests(unittest.TestCase):
    """The torch.fx / TorchScript reader's chain of steps and its float forward, without
    torch (the graphs themselves: heavy_torch.py)."""

    def ops(self, *tail):
        from mlp2rtl_export.torch_io import Op
        return [Op("linear", "node fc1", "fc1", Tensor([[1.0, 0.5], [-1.0, 2.0]]),
                   Tensor([0.0, 0.5])),
                Op("act", "node relu", "relu", act="relu"),
                Op("linear", "node fc2", "fc2", Tensor([[1.0, 0.0], [0.5, -0.5], [0.0, 1.0]]),
                   None)] + [Op(k, "node " + k, k) for k in tail]

    def test_tail_and_float_forward(self):
        from mlp2rtl_export.torch_io import _float_forward, _ops_to_layers
        x = np.array([[1.0, 2.0], [-1.0, 0.5]])
        for kind in ("softmax", "argmax"):
            layers, stages, tail = _ops_to_layers(self.ops(kind), "m")
            self.assertEqual((tail.kind, tail.where), (kind, "node " + kind))
            self.assertEqual([s[2] for s in stages], ["dense", "act", "dense", kind])
            vals, h = _float_forward(layers, x, tail)
            z = vals[-2]  # the logits
            if kind == "softmax":
                e = np.exp(z)
                self.assertTrue(np.allclose(h, e / e.sum(axis=1, keepdims=True)))
            else:
                self.assertEqual(h.tolist(), [[float(np.argmax(r))] for r in z])

    def test_steps_after_the_tail_are_refused(self):
        from mlp2rtl_export.torch_io import _ops_to_layers
        from mlp2rtl_export.torch_io import Op
        ops = self.ops("softmax") + [Op("act", "node relu2", "relu2", act="relu")]
        with self.assertRaises(ExportError) as cm:
            _ops_to_layers(ops, "m")
        self.assertIn("node relu2: comes after the softmax of node softmax: a softmax must "
                      "end the network", str(cm.exception))
        with self.assertRaises(ExportError) as cm:
            _ops_to_layers([Op("softmax", "node s", "s")], "m")
        self.assertIn("node s: a softmax before the first Linear", str(cm.exception))


class QonnxSoftmaxTests(unittest.TestCase):
    """Softmax and ArgMax nodes ending a QONNX graph (written by test_qonnx's encoder)."""

    def write(self, tail):
        return write_onnx(tail)

    def test_softmax_and_argmax(self):
        for attrs in ({}, {"axis": -1}, {"axis": 1}):
            p = self.write([node("Softmax", ["a"], ["y"], **attrs)])
            L = json.loads(from_file(p, name="o"))["layers"]
            self.assertEqual([(x["type"], x["name"]) for x in L],
                             [("dense", "fc1"), ("softmax", "fc1_softmax")])
            self.assertEqual(L[-1], {"type": "softmax", "name": "fc1_softmax",
                                     "quant": "ap_fixed<16,6>"})
        p = self.write([node("ArgMax", ["a"], ["y"], axis=1, keepdims=1)])
        text = from_file(p, name="o")
        L = json.loads(text)["layers"]
        self.assertEqual(L[-1], {"type": "argmax", "name": "fc1_argmax"})
        # --softmax-as-argmax on the Softmax graph gives the ArgMax graph's model
        p = self.write([node("Softmax", ["a"], ["y"])])
        rc, out, err = run_cli([p, "--name", "o", "-o", "-", "--softmax-as-argmax"])
        self.assertEqual(rc, 0, err)
        self.assertEqual(out, text)
        self.assertIn("node 4 softmax (Softmax): the softmax is replaced by the argmax layer "
                      "fc1_argmax", err)

    def test_refusals_name_the_node(self):
        for tail, words in (
                ([node("Softmax", ["a"], ["y"], axis=0)],
                 "node 4 softmax (Softmax): Softmax over axis 0: only the last axis"),
                ([node("ArgMax", ["a"], ["y"])], "ArgMax over axis 0"),
                ([node("ArgMax", ["a"], ["y"], axis=-1, select_last_index=1)],
                 "select_last_index=1"),
                ([node("Softmax", ["a"], ["s"]), node("Relu", ["s"], ["y"])],
                 "node 5 relu (Relu): comes after the softmax of")):
            with self.assertRaises(ExportError) as cm:
                from_file(self.write(tail), name="o")
            self.assertIn(words, str(cm.exception))


class PerElementInputTests(unittest.TestCase):
    def net(self, result):
        from mlp2rtl_export.model import Dense, Net, Tail
        D = Dense([[Fraction(1), Fraction(1, 2)]], None, "linear", "m.keras: layer 1 'd'")
        D.weight_fmt, D.result_fmt, D.post = "ap_fixed<4,2>", result, []
        net = Net("m.keras", [D], input_fmt=["ap_fixed<6,3>"])
        net.tail = Tail("softmax", "m.keras: layer 2 'prob' (Softmax)")
        return net

    def test_a_softmax_needs_one_input_format(self):
        from mlp2rtl_export.model import Options, build_model
        with self.assertRaises(ExportError) as cm:
            build_model(self.net(["ap_fixed<8,4>", "ap_fixed<8,3>"]), Options(name="m"))
        self.assertIn("m.keras: layer 2 'prob' (Softmax): the softmax fc1_softmax reads fc1's "
                      "output, which has one format per element; a softmax takes one format: "
                      "give --layer fc1:result=FORMAT, or use --softmax-as-argmax",
                      str(cm.exception))
        # equal formats are one format; the argmax takes any
        text, _, _ = build_model(self.net(["ap_fixed<8,4>"] * 2), Options(name="m"))
        self.assertEqual(json.loads(text)["layers"][-1]["type"], "softmax")
        text, _, _ = build_model(self.net(["ap_fixed<8,4>", "ap_fixed<8,3>"]),
                                 Options(name="m", softmax_as_argmax=True))
        self.assertEqual(json.loads(text)["layers"][-1], {"type": "argmax", "name": "fc1_argmax"})


@unittest.skipIf(np is None, "needs numpy")
class EvaluateTests(unittest.TestCase):
    """The exporter's evaluation of argmax and softmax layers (mlp2rtl_export.forward)."""

    def doc(self, tail, in_quant="Q8.4"):
        return {"format": "mlp2rtl.model/1", "name": "e",
                "input": {"size": 3, "quant": in_quant}, "layers": [tail]}

    def test_argmax_takes_the_lowest_index_of_equal_maxima(self):
        from mlp2rtl_export.forward import evaluate as ev
        rows = [[1, 2, 2], [3, -1, 3], [-0.5, -0.25, -4], [0, 0, 0]]
        self.assertEqual(ev(self.doc({"type": "argmax", "name": "a"}), rows),
                         [[2 - 1], [0], [1], [0]])

    def test_softmax_by_hand(self):
        # input Q8.4 (W = 8, I = 4, signed), stable: D = ap_ufixed<7,3>, whose 7 bits index
        # the exp table (1024 entries lowered to 2^7); the sum, v and the tables in
        # ap_fixed<18,8,AP_RND,AP_SAT> (10 fractional bits); the inverse table has 1024
        # entries, indexed by v's top 10 bits (steps of 2^-2).
        # x = (0, 0, 0): d = 0, e = exp(-0) = 1 each, S = (1 + 1) + 1 = 3, v = 3, index 12:
        # inv = fl(1/3) cast with AP_RND to 2^-10: 341.33 -> 341/1024; y = 341/1024 in
        # ap_fixed<16,6> (10 fractional bits, trn): exact.
        from mlp2rtl_export.forward import evaluate as ev
        doc = self.doc({"type": "softmax", "name": "s", "quant": "ap_fixed<16,6>"})
        self.assertEqual(ev(doc, [[0, 0, 0]]), [[Fraction(341, 1024)] * 3])
        # x = (1, 0, 0), latency: all 8 bits of x index the exp table (1024 entries lowered
        # to 2^8): expf(1) = 2.7182817 -> AP_RND to 2^-10: 2783.52 -> 2784/1024 = 2.71875,
        # exp(0) = 1; S = (2.71875 + 1) + 1 = 4.71875, v the same, its top 10 bits 18 (4.5):
        # fl(1/4.5) = 0.2222222 -> 227.56 -> 228/1024; y_0 = 2784 * 228 / 2^20 = 619.875/1024
        # -> trn 619/1024, y_1 = y_2 = 228/1024.
        doc = self.doc({"type": "softmax", "name": "s", "quant": "ap_fixed<16,6>",
                        "implementation": "latency"})
        self.assertEqual(ev(doc, [[1, 0, 0]]),
                         [[Fraction(619, 1024), Fraction(228, 1024), Fraction(228, 1024)]])


def hls4ml_cases():
    """fixtures/softmax/hls4ml.json (make_fixtures.py hls4ml-softmax): per case a model of
    one softmax layer on an input format, input vectors, and hls4ml 1.3.0's C-simulated
    outputs of nnet::softmax on them."""
    with open(os.path.join(FIX, "softmax", "hls4ml.json"), encoding="utf-8") as fh:
        d = json.load(fh)
    out = []
    for c in d["cases"]:
        n = len(c["inputs"][0])
        doc = {"format": "mlp2rtl.model/1", "name": "s",
               "input": {"size": n, "quant": c["input"]}, "layers": [c["layer"]]}
        x = [[Fraction(float.fromhex(v)) for v in r] for r in c["inputs"]]
        y = [[Fraction(float.fromhex(v)) for v in r] for r in c["outputs"]]
        out.append((c["name"], doc, x, y))
    return out


@unittest.skipIf(np is None, "needs numpy")
class Hls4mlSoftmaxFixtureTests(unittest.TestCase):
    def test_evaluation_is_bit_exact_with_hls4ml(self):
        # stable and latency, default and explicit tables, sizes, formats, exp_scale,
        # unsigned inputs, 3 to 10 classes: 128 vectors each
        for name, doc, x, y in hls4ml_cases():
            got = evaluate(doc, x)
            bad = [(r, g, w) for r, (g, w) in enumerate(zip(got, y)) if g != w]
            self.assertEqual(len(got), len(y))
            self.assertEqual(bad, [], "%s: %d/%d vectors differ from hls4ml" % (
                name, len(bad), len(y)))


class CompilerTests(unittest.TestCase):
    """`mlp2rtl check` (and `sim`) on exported files.  The argmax ones pass with the
    current compiler; the softmax ones need a compiler that has the softmax layer."""

    def setUp(self):
        if BIN is None:
            self.fail("needs the mlp2rtl binary (MLP2RTL_BIN, or cargo build --release)")
        self.tmp = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.tmp.cleanup()

    def models(self, argmax):
        """(what, model text) of each source kind, with a softmax or its argmax."""
        out = []
        extra = dict(softmax_as_argmax=argmax)
        j = write_float_json(["relu", "softmax"])
        out.append(("float json", from_file(j, name="m", input_quant="Q8.4",
                                            weight_quant="Q8.4", **extra)))
        out.append(("torch", from_torch(torch_net(Softmax()), name="t",
                                        input_quant="Q8.4", weight_quant="Q8.4", **extra)))
        o = write_onnx([node("Softmax", ["a"], ["y"])])
        out.append(("qonnx", from_file(o, name="o", **extra)))
        if np is not None:
            src = os.path.join(FIX, "qkeras_v3", "po2_tanh.keras")
            p = edited_keras(src, os.path.join(self.tmp.name, "q.keras"), lambda cfg: cfg[
                "config"]["layers"].append({"class_name": "Activation", "config": {
                    "name": "prob", "activation": "softmax"}}))
            out.append(("qkeras", from_file(p, name="q", activation_semantics="source",
                                            **extra)))
        if np is not None:
            src = os.path.join(FIX, "hgq2", "jet.keras")
            p = edited_keras(src, os.path.join(self.tmp.name, "h.keras"), lambda cfg: cfg[
                "config"]["layers"].append({"class_name": "Softmax", "config": {
                    "name": "prob", "axis": -1}}))
            out.append(("hgq2", from_file(p, name="h", **extra)))
        if keras is not None and np is not None:
            k = KerasSoftmaxTests()
            k.tmp, k.w = self.tmp, classifier_weights()
            p, _ = k.save("layer")
            out.append(("keras", from_file(p, name="k", **OPTS, **extra)))
        return out

    def check(self, text):
        m = os.path.join(self.tmp.name, "m.json")
        with open(m, "w") as fh:
            fh.write(text)
        return subprocess.run([BIN, "check", m], capture_output=True, text=True)

    def checked(self, argmax):
        """The source kinds whose exported model `mlp2rtl check` refuses, with its message;
        and the kinds checked."""
        bad, kinds = [], []
        for what, text in self.models(argmax=argmax):
            kinds.append(what)
            r = self.check(text)
            word = "argmax" if argmax else "softmax"
            if r.returncode != 0 or word not in r.stdout:
                bad.append("%s: exit %d: %s" % (what, r.returncode, r.stderr.strip()))
        return bad, kinds

    def test_argmax_models_pass_check(self):
        bad, kinds = self.checked(argmax=True)
        self.assertEqual(bad, [])
        self.assertGreaterEqual(len(kinds), 3)

    def test_softmax_models_pass_check(self):
        # needs mlp2rtl with the softmax layer
        bad, _ = self.checked(argmax=False)
        self.assertEqual(bad, [], "\n".join(bad))

    def sim_equals_evaluate(self, text, x):
        from test_fixtures import sim
        self.assertEqual(sim(text, x), evaluate(text, x))

    @unittest.skipIf(np is None, "needs numpy")
    def test_sim_of_argmax_equals_the_exporters_evaluation(self):
        x = classifier_weights()[4][:, :2]
        for what, text in self.models(argmax=True)[:2]:
            self.sim_equals_evaluate(text, x)

    def test_sim_of_softmax_is_bit_exact_with_hls4ml(self):
        # needs mlp2rtl with the softmax layer
        from test_fixtures import sim
        for name, doc, x, y in hls4ml_cases():
            got = sim(json.dumps(doc), x)
            bad = sum(1 for g, w in zip(got, y) if g != w)
            self.assertEqual(bad, 0, "%s: %d/%d vectors differ from hls4ml" % (
                name, bad, len(y)))

    @unittest.skipIf(np is None, "needs numpy")
    def test_sim_of_softmax_equals_the_exporters_evaluation(self):
        # needs mlp2rtl with the softmax layer: the compiler's softmax and the exporter's
        # evaluation of the contract agree bit for bit, both implementations
        x = classifier_weights()[4][:, :2]
        j = write_float_json(["relu", "softmax"])
        for impl in ("stable", "latency"):
            for last in (None, "ap_fixed<16,6>", "ap_fixed<10,4,AP_RND,AP_SAT>"):
                text = from_file(j, name="m", input_quant="Q8.4", weight_quant="Q8.4",
                                 last_result_quant=last, softmax_implementation=impl)
                self.sim_equals_evaluate(text, x)


if __name__ == "__main__":
    unittest.main()
