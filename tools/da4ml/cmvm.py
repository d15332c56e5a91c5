"""The constant matrices of a model.json, for comparing mlp2rtl's shift-add layers with da4ml.

    python cmvm.py MODEL.json OUT_DIR

For every dense layer L of the model this writes
  OUT_DIR/L/model.json   a one-layer model.json v1: the same input format and weights, zero
                         bias and a result format that holds the exact accumulator, so the
                         hardware is the constant-matrix product alone (no bias adders, no cast);
  OUT_DIR/L/da4ml/       da4ml's Verilog for the same matrix and input interval
                         (cmvm.solve with its defaults, VerilogModel.write);
and prints one JSON line per layer: name, shape, non-zero weights, da4ml's adder count and
latency. Runs in the venv of tools/da4ml/setup.sh.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
from da4ml.cmvm import solve
from da4ml.codegen.rtl.rtl_model import VerilogModel


def parse(q):
    """(bits, integer bits, signed) of a QM.N / UQM.N / ap_fixed<...> format string."""
    q = q.strip()
    for pre, signed in (('ap_fixed<', True), ('ap_ufixed<', False)):
        if q.startswith(pre):
            a = q[len(pre):-1].split(',')
            return int(a[0]), int(a[1]), signed
    signed = not q.startswith('UQ')
    m, n = q[2:].split('.') if not signed else q[1:].split('.')
    return int(m), int(n), signed


def interval(q):
    bits, ib, signed = parse(q)
    step = 2.0 ** -(bits - ib)
    if signed:
        return (-(2.0 ** (ib - 1)), 2.0 ** (ib - 1) - step, step)
    return (0.0, 2.0 ** ib - step, step)


def main():
    model, out = Path(sys.argv[1]), Path(sys.argv[2])
    m = json.loads(model.read_text())
    q_in = m['input']['quant']
    for layer in m['layers']:
        if layer['type'] != 'dense':
            if 'quant' in layer:
                q_in = layer['quant']
            continue
        name = layer['name']
        k = np.array(layer['kernel'], dtype=np.float64)
        n_in, n_out = k.shape
        bits, ib, signed = parse(q_in)
        wbits, wib, _ = parse(layer['weight_quant'])
        frac = (bits - ib) + (wbits - wib)
        # every product fits bits + wbits; the sum of n_in of them ceil(log2 n_in) more
        acc = bits + wbits + max(1, math.ceil(math.log2(max(n_in, 2))))
        one = {
            'format': m['format'],
            'name': f'cmvm_{name}',
            'input': {'size': n_in, 'quant': q_in},
            'layers': [{
                'type': 'dense',
                'name': name,
                'units': n_out,
                'weight_quant': layer['weight_quant'],
                'bias_quant': layer['weight_quant'],
                'accum_quant': 'auto',
                'result_quant': f'Q{acc}.{acc - frac}',
                'kernel': layer['kernel'],
                'bias': [0.0] * n_out,
            }],
        }
        d = out / name
        d.mkdir(parents=True, exist_ok=True)
        (d / 'model.json').write_text(json.dumps(one))
        sol = solve(k.astype(np.float32), qintervals=[interval(q_in)] * n_in)
        VerilogModel(sol, name, str(d / 'da4ml')).write()
        adders = sum(1 for s in sol.solutions for op in s.ops if op.opcode in (0, 1))
        print(json.dumps({
            'layer': name, 'shape': [n_in, n_out], 'nonzero': int((k != 0).sum()),
            'da4ml_adders': adders, 'da4ml_latency': list(sol.latency),
            'stages': len(sol.solutions),
        }), flush=True)


if __name__ == '__main__':
    main()
