"""The QONNX reader on small graphs written here with a minimal protobuf encoder (the
field numbers of onnx.proto): what it accepts exactly, and what it refuses, naming the node.
The files saved by Brevitas / qonnx themselves are in test_fixtures.py."""

import contextlib
import io
import os
import struct
import sys
import tempfile
import unittest
from fractions import Fraction

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from mlp2rtl_export import ExportError  # noqa: E402
from mlp2rtl_export.cli import main  # noqa: E402
from mlp2rtl_export.onnx_io import read_qonnx  # noqa: E402


def _varint(n):
    n &= (1 << 64) - 1
    out = b""
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out += bytes([b | 0x80])
        else:
            return out + bytes([b])


def _f(num, payload):
    """A field: ints as varints, bytes/str length-delimited."""
    if isinstance(payload, int):
        return _varint(num << 3) + _varint(payload)
    if isinstance(payload, str):
        payload = payload.encode()
    return _varint(num << 3 | 2) + _varint(len(payload)) + payload


def tensor(name, dims, vals):
    b = b"".join(_f(1, d) for d in dims) + _f(2, 1) + _f(8, name)
    return b + _f(9, struct.pack("<%df" % len(vals), *vals))


def attr(name, v):
    if isinstance(v, str):
        return _f(1, name) + _f(4, v) + _f(20, 3)
    return _f(1, name) + _f(3, v) + _f(20, 2)


def node(op, ins, outs, **attrs):
    b = b"".join(_f(1, i) for i in ins) + b"".join(_f(2, o) for o in outs) + _f(3, op.lower())
    b += _f(4, op)
    if op == "Quant":
        b += _f(7, "qonnx.custom_op.general")
    return b + b"".join(_f(5, attr(k, v)) for k, v in attrs.items())


def model(nodes, inits, inp="x", out="y"):
    g = b"".join(_f(1, n) for n in nodes) + _f(2, "g") + b"".join(_f(5, t) for t in inits)
    g += _f(11, _f(1, inp)) + _f(12, _f(1, out))
    return _f(1, 8) + _f(7, g)


def quant(x, y, scale, bits, zp=0.0, signed=1, narrow=0, prefix=None):
    p = prefix or y
    inits = [tensor(p + "_s", [], [scale]), tensor(p + "_z", [], [zp]),
             tensor(p + "_b", [], [float(bits)])]
    return node("Quant", [x, p + "_s", p + "_z", p + "_b"], [y], signed=signed, narrow=narrow,
                rounding_mode="ROUND"), inits


class QonnxReaderTests(unittest.TestCase):
    def write(self, nodes, inits):
        d = tempfile.mkdtemp()
        p = os.path.join(d, "m.onnx")
        with open(p, "wb") as fh:
            fh.write(model(nodes, inits))
        return p

    def chain(self, w_scale=0.25, x_zp=0.0, extra=()):
        """x -> Quant(2^-2, 8 bits) -> MatMul(W quantized 2^-2) -> Add(b) -> Relu -> Quant."""
        qx, ix = quant("x", "xq", 0.25, 8, zp=x_zp)
        qw, iw = quant("w", "wq", w_scale, 4, narrow=1)
        qa, ia = quant("r", "y", 0.5, 6, signed=0)
        nodes = [qx, qw, node("MatMul", ["xq", "wq"], ["mm"]), node("Add", ["mm", "b"], ["a"]),
                 node("Relu", ["a"], ["r"]), qa] + list(extra)
        inits = ix + iw + ia + [tensor("w", [2, 2], [0.3, -0.6, 1.0, 0.125]),
                                tensor("b", [2], [0.5, -0.25])]
        return nodes, inits

    def test_exact_values_and_formats(self):
        net = read_qonnx(self.write(*self.chain()))
        self.assertEqual(net.input_fmt, "ap_fixed<8,6>")
        L = net.layers[0]
        # W / 2^-2 = [1.2, -2.4, 4, 0.5] -> round half even [1, -2, 4, 0], narrow 4-bit
        # signed codes [-7, 7]: [0.25, -0.5, 1.0, 0.0]
        self.assertEqual(L.kernel, [[Fraction(1, 4), Fraction(-1, 2)], [1, 0]])
        self.assertEqual(L.weight_fmt, "ap_fixed<4,2>")
        self.assertEqual(L.bias, [Fraction(1, 2), Fraction(-1, 4)])
        self.assertTrue(L.bias_unquantized)
        self.assertEqual((L.act, L.act_fmt), ("relu", "ap_ufixed<6,5,AP_RND_CONV,AP_SAT>"))

    def refused(self, nodes, inits, *words):
        p = self.write(nodes, inits)
        with self.assertRaises(ExportError) as cm:
            read_qonnx(p)
        for w in words:
            self.assertIn(w, str(cm.exception))
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = main([p, "--name", "q", "-o", os.path.join(os.path.dirname(p), "o.json")])
        self.assertEqual(rc, 1)
        self.assertNotIn("Traceback", err.getvalue())
        self.assertFalse(os.path.exists(os.path.join(os.path.dirname(p), "o.json")))

    def test_refusals_name_the_node(self):
        self.refused(*self.chain(w_scale=0.3), "m.onnx: node 1", "not a power of two",
                     "Int8WeightPerTensorFixedPoint")
        self.refused(*self.chain(x_zp=3.0), "node 0", "zero point")
        nodes, inits = self.chain()
        nodes[3] = node("Add", ["mm", "xq"], ["a"])  # a skip connection
        self.refused(nodes, inits, "used 2 times", "skip connection")
        nodes, inits = self.chain()
        nodes[4] = node("LeakyRelu", ["a"], ["r"])
        self.refused(nodes, inits, "node 4 leakyrelu (LeakyRelu)", "not supported")

    def test_not_onnx(self):
        d = tempfile.mkdtemp()
        p = os.path.join(d, "x.onnx")
        with open(p, "wb") as fh:
            fh.write(b"\xff\xff\xff")
        with self.assertRaises(ExportError) as cm:
            read_qonnx(p)
        self.assertIn("not an ONNX model", str(cm.exception))


if __name__ == "__main__":
    unittest.main()
