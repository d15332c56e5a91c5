//! `mlp2rtl export-hls4ml`: the Keras model and hls4ml configuration under which hls4ml 1.3.0
//! computes exactly the model's arithmetic (where it can: docs/hls4ml.md lists where it cannot).
//!
//! HDF5 is not written from here: the folder holds the Keras model config (JSON), the weights as
//! exact decimals (JSON), the hls4ml config with every type given per layer, and a Python script
//! (`build_hls4ml.py`, the same file as tools/hls4ml_peer/hls4ml_project.py) that builds the
//! Keras model, saves it as `.keras` and `.h5`, converts it with hls4ml and, on request, runs
//! hls4ml's C simulation on raw input codes.

use crate::model::{ActFunc, Layer, LayerKind, Network, Softmax};
use crate::quant::{ActKind, Format, Rounding};
use serde_json::{Map, Number, Value, json};
use std::collections::HashSet;

/// The script written beside the configs (also what tools/hls4ml_peer/peer.py imports).
pub const SCRIPT: &str = include_str!("../tools/hls4ml_peer/hls4ml_project.py");

/// hls4ml 1.3.0's fixed table ranges (log2): tanh covers [-4, 4), sigmoid [-8, 8).
fn hls4ml_range_log2(kind: ActKind) -> i32 {
    match kind {
        ActKind::Tanh => 2,
        ActKind::Sigmoid => 3,
    }
}

/// hls4ml's spelling: always with the modes.
fn ap(f: &Format) -> String {
    f.ap()
}

/// The names hls4ml 1.3.0's Keras 3 front end gives the layers: a name already used gets `_0`,
/// `_1`, ...; its set of used names starts as the letters of "input" (i, n, p, u, t).
pub fn hls4ml_names(input: &str, layers: &[String]) -> Vec<String> {
    let mut used: HashSet<String> = "input".chars().map(|c| c.to_string()).collect();
    let mut out = Vec::new();
    for name in std::iter::once(input).chain(layers.iter().map(|s| s.as_str())) {
        let mut n = name.to_string();
        if used.contains(&n) {
            let mut i = 0;
            while used.contains(&format!("{name}_{i}")) {
                i += 1;
            }
            n = format!("{name}_{i}");
        }
        used.insert(n.clone());
        out.push(n);
    }
    out
}

fn num(text: String) -> Value {
    // serde_json's arbitrary_precision keeps the decimal text as written
    Value::Number(text.parse::<Number>().expect("a decimal is a JSON number"))
}

/// What hls4ml cannot express in this model: one line per layer and reason.
pub fn limits(net: &Network) -> Vec<String> {
    let mut out = Vec::new();
    let lab = |l: &Layer| format!("layer {} ({})", l.index, l.name);
    if net.input.fmt.bits > 53 {
        out.push(format!(
            "input format {} is wider than 53 bits: its values do not pass through float64",
            net.input.fmt
        ));
    }
    if net.input.elems.is_some() {
        out.push("input: per-element formats: an hls4ml input layer has one precision for the whole vector".to_string());
    }
    for l in &net.layers {
        if l.out_elems.is_some() {
            out.push(format!(
                "{}: per-element formats: an hls4ml layer config has one result precision per layer",
                lab(l)
            ));
        }
        let (src, dst) = match &l.kind {
            LayerKind::ArgMax => {
                out.push(format!(
                    "{}: argmax: hls4ml 1.3.0 has no argmax layer; the Keras model ends before it",
                    lab(l)
                ));
                continue;
            }
            LayerKind::Softmax(sm) => {
                out.extend(
                    softmax_limits(l, sm)
                        .into_iter()
                        .map(|m| format!("{}: {m}", lab(l))),
                );
                (sm.acc, l.out_fmt)
            }
            LayerKind::Dense(d) => {
                if d.w_fmt.bits > 53 || (d.bias.is_some() && d.b_fmt.bits > 53) {
                    out.push(format!(
                        "{}: weights wider than 53 bits do not pass through Keras' float64 weights",
                        lab(l)
                    ));
                }
                (d.acc, d.result)
            }
            LayerKind::Act(a) => {
                match &a.func {
                    ActFunc::Exact(k) => out.push(format!(
                        "{}: exact {} has no hls4ml counterpart (hls4ml has only tables); the export uses hls4ml's default table (1024 entries, ap_fixed<18,8>), which gives other bits",
                        lab(l),
                        k.name()
                    )),
                    ActFunc::Table(t) => {
                        if t.range_log2 != hls4ml_range_log2(t.kind) {
                            out.push(format!(
                                "{}: {} table range 2^{}: hls4ml's {} table range is fixed at {}",
                                lab(l),
                                t.kind.name(),
                                t.range_log2,
                                t.kind.name(),
                                1 << hls4ml_range_log2(t.kind)
                            ));
                        }
                        // x·N/(2R) is truncated to the input's grid inside hls4ml
                        let n_over_2r = t.size.trailing_zeros() as i32 - 1 - t.range_log2;
                        if l.in_fmt.frac() < 0 && n_over_2r < 0 {
                            out.push(format!(
                                "{}: input {} has {} fractional bits and the table has {} entries: hls4ml truncates x·N/(2R) to the input's grid before indexing, the spec does not",
                                lab(l),
                                l.in_fmt,
                                l.in_fmt.frac(),
                                t.size
                            ));
                        }
                        // the int index of nnet::tanh overflows from x·N/(2R) ≥ 2^31 − N/2
                        let top = l.in_fmt.int - i32::from(l.in_fmt.signed) + n_over_2r;
                        if top >= 31 {
                            out.push(format!(
                                "{}: input {} reaches |x·N/(2R)| ≥ 2^31 − N/2: hls4ml's 32-bit table index wraps or overflows there, the spec clamps",
                                lab(l),
                                l.in_fmt
                            ));
                        }
                    }
                    ActFunc::HardTanh => out.push(format!(
                        "{}: hard_tanh: hls4ml 1.3.0's Keras 3 front end emits it without slope/shift and the C++ does not compile",
                        lab(l)
                    )),
                    _ => {}
                }
                let src = match &a.func {
                    ActFunc::Table(t) => t.fmt,
                    _ => l.in_fmt,
                };
                (src, a.out)
            }
        };
        if dst.bits > 53 {
            out.push(format!(
                "{}: output format {} is wider than 53 bits: its values do not pass through float64",
                lab(l),
                dst
            ));
        }
        if dst.rounding != Rounding::Trn && dst.frac() <= -src.int {
            out.push(format!(
                "{}: the cast {} → {} has every source bit below the destination's LSB with rounding {}: ap_fixed's C simulation aborts on it",
                lab(l),
                src,
                dst,
                dst.rounding.name()
            ));
        }
    }
    out
}

/// Where a softmax differs from what hls4ml 1.3.0 derives from its config (one `TableSize`, the
/// distance format from the input's, no exp_scale): each a sentence.
fn softmax_limits(l: &Layer, sm: &Softmax) -> Vec<String> {
    let mut out = Vec::new();
    let size = sm.exp_a.len().max(sm.inv.len());
    // hls4ml lowers TableSize to 2^min(input width, inverse table width), and for `stable` the
    // exp table's further to 2^(distance width)
    let t = size.min(1 << l.in_fmt.bits.min(sm.inv_fmt.bits).min(20));
    let exp_t = if sm.stable {
        t.min(1 << (l.in_fmt.bits - u32::from(l.in_fmt.signed)).min(20))
    } else {
        t
    };
    if (exp_t, t) != (sm.exp_a.len(), sm.inv.len()) {
        out.push(format!(
            "softmax tables of {} and {} entries: from one table_size hls4ml makes {exp_t} and {t}",
            sm.exp_a.len(),
            sm.inv.len()
        ));
    }
    if sm.stable {
        let s = u32::from(l.in_fmt.signed);
        let d = Format::uq(l.in_fmt.bits - s, l.in_fmt.int - s as i32);
        if sm.norm != d {
            out.push(format!(
                "softmax distance format {}: hls4ml's is {} (from the input format)",
                sm.norm,
                ap(&d)
            ));
        }
    }
    if sm.exp_scale.parse::<f64>().map(|v| v as f32) != Ok(1.0) {
        out.push(format!(
            "softmax exp_scale {}: hls4ml's config sets only 1.0",
            sm.exp_scale
        ));
    }
    out
}

/// The files of the export folder: (name, text).
pub fn files(net: &Network, model_text: &str) -> Vec<(String, String)> {
    let layer_names: Vec<String> = net.layers.iter().map(|l| l.name.clone()).collect();
    let lower: HashSet<String> = layer_names.iter().map(|n| n.to_lowercase()).collect();
    let mut input_name = "mlp2rtl_input".to_string();
    while lower.contains(&input_name.to_lowercase()) {
        input_name.push('_');
    }
    let hls = hls4ml_names(&input_name, &layer_names);

    // Keras model config (Keras 3 Sequential)
    let mut klayers = vec![json!({
        "module": "keras.layers", "class_name": "InputLayer", "registered_name": null,
        "config": {"name": input_name, "batch_shape": [null, net.input.size], "dtype": "float64",
                   "sparse": false}
    })];
    let mut weights = Map::new();
    let mut names_cfg = Map::new();
    let mut expect = Map::new();
    names_cfg.insert(
        hls[0].clone(),
        json!({"Precision": {"result": ap(&net.input.fmt.plain())}, "Trace": true}),
    );
    expect.insert(
        hls[0].clone(),
        json!({"result_t": ap(&net.input.fmt.plain())}),
    );
    for (k, l) in net.layers.iter().enumerate() {
        let hname = &hls[k + 1];
        match &l.kind {
            // (no Keras counterpart: `limits` says so)
            LayerKind::ArgMax => break,
            LayerKind::Dense(d) => {
                klayers.push(json!({
                    "module": "keras.layers", "class_name": "Dense", "registered_name": null,
                    "config": {"name": l.name, "dtype": "float64", "units": l.n_out,
                               "activation": "linear", "use_bias": d.bias.is_some()}
                }));
                let kernel: Vec<Value> = d
                    .w
                    .iter()
                    .map(|row| Value::Array(row.iter().map(|&c| num(d.w_fmt.decimal(c))).collect()))
                    .collect();
                let mut w = Map::new();
                w.insert("kernel".into(), Value::Array(kernel));
                let mut prec = Map::new();
                prec.insert("weight".into(), ap(&d.w_fmt.plain()).into());
                let mut exp = Map::new();
                exp.insert("weight_t".into(), ap(&d.w_fmt.plain()).into());
                if let Some(b) = &d.bias {
                    w.insert(
                        "bias".into(),
                        Value::Array(b.iter().map(|&c| num(d.b_fmt.decimal(c))).collect()),
                    );
                    prec.insert("bias".into(), ap(&d.b_fmt.plain()).into());
                    exp.insert("bias_t".into(), ap(&d.b_fmt.plain()).into());
                }
                prec.insert("accum".into(), ap(&d.acc.plain()).into());
                prec.insert("result".into(), ap(&d.result).into());
                exp.insert("accum_t".into(), ap(&d.acc.plain()).into());
                exp.insert("result_t".into(), ap(&d.result).into());
                weights.insert(l.name.clone(), Value::Object(w));
                names_cfg.insert(
                    hname.clone(),
                    json!({"Precision": prec, "ReuseFactor": 1, "Strategy": "Latency", "Trace": true}),
                );
                expect.insert(hname.clone(), Value::Object(exp));
            }
            LayerKind::Softmax(sm) => {
                klayers.push(json!({
                    "module": "keras.layers", "class_name": "Activation", "registered_name": null,
                    "config": {"name": l.name, "dtype": "float64", "activation": "softmax"}
                }));
                // hls4ml 1.3.0 takes the accumulator from Precision, but the three table types
                // only from the layer keys exp_table_t, inv_table_t and inv_inp_t
                let prec = json!({"result": ap(&l.out_fmt), "accum": ap(&sm.acc)});
                let size = sm.exp_a.len().max(sm.inv.len());
                names_cfg.insert(
                    hname.clone(),
                    json!({"Precision": prec, "Trace": true, "TableSize": size,
                           "exp_table_t": ap(&sm.exp_fmt), "inv_table_t": ap(&sm.inv_fmt),
                           "inv_inp_t": ap(&sm.inv_inp),
                           "Implementation": if sm.stable { "stable" } else { "latency" }}),
                );
                expect.insert(
                    hname.clone(),
                    json!({"result_t": ap(&l.out_fmt), "exp_table_t": ap(&sm.exp_fmt),
                           "inv_table_t": ap(&sm.inv_fmt), "accum_t": ap(&sm.acc),
                           "inv_inp_t": ap(&sm.inv_inp), "table_size": size}),
                );
            }
            LayerKind::Act(a) => {
                let act = match &a.func {
                    ActFunc::Table(t) => t.kind.name(),
                    ActFunc::Exact(k) => k.name(),
                    ActFunc::Relu => "relu",
                    ActFunc::HardTanh => "hard_tanh",
                    ActFunc::Linear => "linear",
                };
                klayers.push(json!({
                    "module": "keras.layers", "class_name": "Activation", "registered_name": null,
                    "config": {"name": l.name, "dtype": "float64", "activation": act}
                }));
                let mut c = Map::new();
                c.insert("Precision".into(), json!({"result": ap(&a.out)}));
                c.insert("Trace".into(), true.into());
                let mut exp = Map::new();
                exp.insert("result_t".into(), ap(&a.out).into());
                let table = match &a.func {
                    ActFunc::Table(t) => Some((ap(&t.fmt), t.size)),
                    // the nearest hls4ml has: its default table (flagged by `limits`)
                    ActFunc::Exact(_) => Some((ap(&Format::q(18, 8)), 1024)),
                    _ => None,
                };
                if let Some((tq, size)) = table {
                    // hls4ml 1.3.0 reads the table type from the layer key table_t
                    c.insert("table_t".into(), tq.clone().into());
                    c.insert("table_size".into(), size.into());
                    exp.insert("table_t".into(), tq.into());
                    exp.insert("table_size".into(), size.into());
                }
                names_cfg.insert(hname.clone(), Value::Object(c));
                expect.insert(hname.clone(), Value::Object(exp));
            }
        }
    }
    let keras = json!({
        "module": "keras", "class_name": "Sequential", "registered_name": null,
        "config": {"name": net.name, "layers": klayers}
    });
    let out_fmt = net.output_fmt();
    let limits = limits(net);
    let hls_cfg = json!({
        "model": net.name,
        "bit_exact": limits.is_empty(),
        "limits": limits,
        "input": {"size": net.input.size, "format": ap(&net.input.fmt.plain())},
        "output": {"size": net.output_size(), "format": ap(&out_fmt)},
        "convert": {"backend": "Vitis", "io_type": "io_parallel", "project_name": net.name},
        "hls_config": {
            "Model": {"Precision": "ap_fixed<16,6>", "ReuseFactor": 1, "Strategy": "Latency"},
            "LayerName": names_cfg
        },
        "expect": expect,
        "keras_layer_names": hls,
    });
    let readme = readme(net, &limits);
    let pretty = |v: &Value| serde_json::to_string_pretty(v).expect("JSON") + "\n";
    vec![
        ("model.json".into(), model_text.to_string()),
        ("keras_model.json".into(), pretty(&keras)),
        (
            "weights.json".into(),
            serde_json::to_string(&Value::Object(weights)).expect("JSON") + "\n",
        ),
        ("hls4ml_config.json".into(), pretty(&hls_cfg)),
        ("build_hls4ml.py".into(), SCRIPT.to_string()),
        ("README.txt".into(), readme),
    ]
}

fn readme(net: &Network, limits: &[String]) -> String {
    let mut s = format!(
        "{name}: the Keras model and hls4ml 1.3.0 configuration that compute the model's arithmetic\n\
         (written by mlp2rtl {v} export-hls4ml).\n\n\
         files\n\
         \x20 model.json           the model (as given)\n\
         \x20 keras_model.json     Keras 3 model config (Sequential: Input, Dense, Activation)\n\
         \x20 weights.json         kernel [inputs][units] and bias per dense layer, exact decimals\n\
         \x20 hls4ml_config.json   hls_config for hls4ml.converters.convert_from_keras_model (every type\n\
         \x20                      per layer), the conversion options, and the types to expect after it\n\
         \x20 build_hls4ml.py      builds the Keras model, saves model.keras / model.h5, converts it\n\n\
         use (Python with hls4ml==1.3.0, keras==3.15.1, jax; KERAS_BACKEND=jax)\n\
         \x20 python3 build_hls4ml.py                      model.keras, model.h5, hls4ml project in hls4ml_prj/\n\
         \x20 python3 build_hls4ml.py --predict X.csv Y.csv   also compile and run hls4ml's C simulation:\n\
         \x20                                              raw input codes in, raw output codes out (as\n\
         \x20                                              `mlp2rtl sim --raw`)\n\n",
        name = net.name,
        v = crate::VERSION
    );
    if limits.is_empty() {
        s.push_str(
            "bit-exact: every layer lies where hls4ml and the spec agree (table entries with many\n\
             fractional bits: see docs/hls4ml.md; tools/hls4ml_peer/peer.py --check-domain checks them).\n",
        );
    } else {
        s.push_str("NOT bit-exact: hls4ml cannot express this model exactly:\n");
        for l in limits {
            s.push_str(&format!("  - {l}\n"));
        }
    }
    s
}
