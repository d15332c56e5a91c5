//! The model: parsed (json), checked (validate), and the typed, validated `Network` that every
//! later stage takes. A `Network` can only be built by `validate`.

pub mod json;
pub mod names;
mod validate;

pub use validate::{LoadOptions, load_file, load_str};

use crate::quant::{ActKind, Format};

/// A validated network. Weights are raw codes of their formats.
#[derive(Debug, Clone)]
pub struct Network {
    pub name: String,
    /// Where the model came from (for messages).
    pub source: String,
    /// First 16 hex digits of the SHA-256 of the model file's bytes.
    pub hash: String,
    pub input: InputSpec,
    pub layers: Vec<Layer>,
    pub output_names: Vec<String>,
    /// Warnings found while validating (e.g. tables hls4ml computes differently).
    pub warnings: Vec<String>,
    /// Largest change made by `--quantize-weights`, as text, if any value was changed.
    pub quantize_report: Option<String>,
}

#[derive(Debug, Clone)]
pub struct InputSpec {
    pub size: usize,
    /// The input's format; with per-element formats, the layer-wide format that holds every
    /// element exactly (what values are held in inside the compiler).
    pub fmt: Format,
    /// Per-element formats (model format: per-element formats), when they are not all one.
    pub elems: Option<Vec<Format>>,
    pub names: Vec<String>,
}

impl InputSpec {
    /// Element e's own format.
    pub fn elem(&self, e: usize) -> Format {
        self.elems.as_ref().map_or(self.fmt, |v| v[e])
    }
}

#[derive(Debug, Clone)]
pub struct Layer {
    pub name: String,
    pub index: usize,
    pub n_in: usize,
    pub n_out: usize,
    /// Format of the values this layer reads (previous layer's output, or the input format).
    pub in_fmt: Format,
    /// Format of the values it produces (with per-element formats, the layer-wide format that
    /// holds every element exactly).
    pub out_fmt: Format,
    /// Per-element formats of its input (the previous layer's `out_elems`, or the input's).
    pub in_elems: Option<Vec<Format>>,
    /// Per-element formats of its output, when they are not all `out_fmt`.
    pub out_elems: Option<Vec<Format>>,
    pub kind: LayerKind,
}

#[derive(Debug, Clone)]
pub enum LayerKind {
    Dense(Dense),
    Act(Activation),
    /// The index of the largest input (ties: the lowest index), as an unsigned integer.
    ArgMax,
    /// hls4ml's table softmax (model format: softmax).
    Softmax(Softmax),
}

/// A softmax in hls4ml's arithmetic (`latency` or `stable`): the exp table read by the top
/// bits of each input (or of its distance to the maximum), the sum, the inverse table read by
/// the top bits of the sum, and one product per element.
#[derive(Debug, Clone)]
pub struct Softmax {
    /// `stable` (the distance to the maximum indexes the exp table) or `latency` (the input).
    pub stable: bool,
    /// E, the exp table's format (its entries are cast to A when read).
    pub exp_fmt: Format,
    /// I, the inverse table's format.
    pub inv_fmt: Format,
    /// A, the format of the exp values and of every partial sum.
    pub acc: Format,
    /// V, the format of the sum that indexes the inverse table.
    pub inv_inp: Format,
    /// D, the format of the distances to the maximum (`stable`); for `latency` the input's.
    pub norm: Format,
    /// exp_scale as written (a decimal).
    pub exp_scale: String,
    /// log2 of the exp table's size (n_e) and of the inverse table's (n_v).
    pub exp_bits: u32,
    pub inv_bits: u32,
    /// exp_table[j], codes of E.
    pub exp_entries: Vec<i128>,
    /// cast_A(exp_table[j]), codes of A: what a read of the exp table gives.
    pub exp_a: Vec<i128>,
    /// inv_table[j], codes of I.
    pub inv: Vec<i128>,
}

impl Softmax {
    /// `top_k(code, fmt)` of the contract: the unsigned number of the `k` most significant bits
    /// of `code` in `fmt`'s width.
    pub fn top(code: i128, fmt: &Format, k: u32) -> usize {
        let u = (code as u128) & crate::quant::mask(fmt.bits);
        (u >> (fmt.bits - k)) as usize
    }
    /// The exp table's index of element `x` (a code of the input format `xf`) given the
    /// maximum `m` of the vector (`stable`; ignored otherwise).
    pub fn exp_index(&self, x: i128, m: i128, xf: &Format) -> usize {
        if self.stable {
            let d = crate::quant::cast(m - x, xf.frac(), &self.norm);
            Self::top(d, &self.norm, self.exp_bits)
        } else {
            Self::top(x, xf, self.exp_bits)
        }
    }
    /// The inverse table's index of the sum `s` (a code of A).
    pub fn inv_index(&self, s: i128) -> usize {
        let v = crate::quant::cast(s, self.acc.frac(), &self.inv_inp);
        Self::top(v, &self.inv_inp, self.inv_bits)
    }
    /// One partial sum of the adder tree: cast_A(a + b).
    pub fn add(&self, a: i128, b: i128) -> i128 {
        crate::quant::cast(a + b, self.acc.frac(), &self.acc)
    }
    /// Fractional bits of a product e_i · r.
    pub fn product_frac(&self) -> i32 {
        self.acc.frac() + self.inv_fmt.frac()
    }
}

/// How `nnet::reduce` pairs n > 2 values: the first `L` with the rest, L the largest power of
/// two below n. (n ≤ 2 is one pair or one value.)
fn reduce_split(n: usize) -> usize {
    debug_assert!(n > 2);
    1 << (usize::BITS - 1 - (n - 1).leading_zeros())
}

/// `nnet::reduce` of `v` with `op` (the pairing of the contract's softmax sum).
pub fn reduce<T: Clone>(v: &[T], op: &mut impl FnMut(T, T) -> T) -> T {
    match v.len() {
        1 => v[0].clone(),
        2 => op(v[0].clone(), v[1].clone()),
        n => {
            let l = reduce_split(n);
            let a = reduce(&v[..l], op);
            let b = reduce(&v[l..], op);
            op(a, b)
        }
    }
}

#[derive(Debug, Clone)]
pub struct Dense {
    /// `w[i][j]`: raw code of the weight from input i to unit j.
    pub w: Vec<Vec<i128>>,
    pub w_fmt: Format,
    /// Raw bias codes (in `b_fmt`), if the layer has a bias.
    pub bias: Option<Vec<i128>>,
    pub b_fmt: Format,
    /// The accumulator format A (resolved when `auto`).
    pub acc: Format,
    /// True when A was `auto` (exact; every cast_A is the identity).
    pub acc_auto: bool,
    /// The result format R.
    pub result: Format,
}

impl Dense {
    pub fn units(&self) -> usize {
        self.w.first().map(|r| r.len()).unwrap_or(0)
    }
    pub fn bias_raw(&self, j: usize) -> i128 {
        self.bias.as_ref().map(|b| b[j]).unwrap_or(0)
    }
    pub fn nonzero_weights(&self) -> usize {
        self.w.iter().flatten().filter(|v| **v != 0).count()
    }
    /// Unit j's bias as the accumulator starts from it: a code of A's grid, shifted exactly
    /// onto it under an automatic A (validation guarantees it fits), cast to A otherwise. The
    /// reference and the hardware builders both start their sums here (the reference does not
    /// depend on the hardware IR, so the rule lives with the layer).
    pub fn acc_bias(&self, j: usize) -> i128 {
        if self.acc_auto {
            crate::quant::align(self.bias_raw(j), self.b_fmt.frac(), self.acc.frac())
                .expect("validated: the auto accumulator holds the bias")
        } else {
            crate::quant::cast(self.bias_raw(j), self.b_fmt.frac(), &self.acc)
        }
    }
    /// The left shift that puts a product x·w (x with `in_frac` fractional bits) on the grid of
    /// an automatic accumulator (whose frac is never below the product's); 0 for an explicit
    /// accumulator, to which each product is cast instead. The reference and the hardware
    /// builders both shift by this.
    pub fn product_shift(&self, in_frac: i32) -> u32 {
        if self.acc_auto {
            (self.acc.frac() - (in_frac + self.w_fmt.frac())) as u32
        } else {
            0
        }
    }
    /// Unit j's result when it has no non-zero weight: cast_R of its bias.
    pub fn bias_result(&self, j: usize) -> i128 {
        crate::quant::cast(self.acc_bias(j), self.acc.frac(), &self.result)
    }
    /// Unit j's non-zero weights as (input, raw weight), inputs in order.
    pub fn unit_weights(&self, j: usize) -> Vec<(usize, i128)> {
        self.w
            .iter()
            .enumerate()
            .filter(|(_, r)| r[j] != 0)
            .map(|(i, r)| (i, r[j]))
            .collect()
    }
}

#[derive(Debug, Clone)]
pub struct Activation {
    pub func: ActFunc,
    /// The output format (with `elems`, the layer-wide format that holds every element).
    pub out: Format,
    /// Per-element output formats (element-wise logic only: relu, hard_tanh, linear,
    /// quantize; a table activation with per-element formats is a table in its table format
    /// followed by a quantize layer).
    pub elems: Option<Vec<Format>>,
}

impl Activation {
    /// Element e's own output format.
    pub fn elem(&self, e: usize) -> Format {
        self.elems.as_ref().map_or(self.out, |v| v[e])
    }
}

#[derive(Debug, Clone)]
pub enum ActFunc {
    /// tanh or sigmoid through an hls4ml-style table.
    Table(Table),
    /// tanh or sigmoid, correctly rounded.
    Exact(ActKind),
    Relu,
    HardTanh,
    /// linear / quantize: a cast.
    Linear,
}

#[derive(Debug, Clone)]
pub struct Table {
    pub kind: ActKind,
    /// N (a power of two)
    pub size: usize,
    /// log2 of the range R
    pub range_log2: i32,
    /// table format T
    pub fmt: Format,
    /// table[k] = cast_T(f(2R(k − N/2)/N)), raw codes of T
    pub entries: Vec<i128>,
    /// cast_Q(table[k]), raw codes of the layer's output format
    pub out_entries: Vec<i128>,
}

impl Table {
    /// `index = clamp(trunc_toward_zero(x · N/(2R)) + N/2, 0, N−1)` for x = raw · 2^-frac.
    pub fn index(&self, raw: i128, frac: i32) -> usize {
        crate::quant::table_index(raw, self.shift(frac), self.size)
    }
    /// The shift s with x·N/(2R) = raw · 2^s for inputs with `frac` fractional bits.
    pub fn shift(&self, frac: i32) -> i32 {
        self.size.trailing_zeros() as i32 - 1 - self.range_log2 - frac
    }
}

impl Layer {
    pub fn type_name(&self) -> &'static str {
        match &self.kind {
            LayerKind::Dense(_) => "dense",
            LayerKind::ArgMax => "argmax",
            LayerKind::Softmax(_) => "softmax",
            LayerKind::Act(a) => match &a.func {
                ActFunc::Table(t) => t.kind.name(),
                ActFunc::Exact(k) => k.name(),
                ActFunc::Relu => "relu",
                ActFunc::HardTanh => "hard_tanh",
                ActFunc::Linear => "linear",
            },
        }
    }
    /// "layer 2 (`fc2`)" — how messages name a layer.
    pub fn label(&self) -> String {
        format!("layer {} (`{}`)", self.index, self.name)
    }
}

impl Network {
    /// Output element e's own format.
    pub fn output_elem(&self, e: usize) -> Format {
        match self.layers.last() {
            Some(l) => l.out_elems.as_ref().map_or(l.out_fmt, |v| v[e]),
            None => self.input.elem(e),
        }
    }
    /// The output's per-element formats, when they are not all one.
    pub fn output_elems(&self) -> Option<&Vec<Format>> {
        match self.layers.last() {
            Some(l) => l.out_elems.as_ref(),
            None => self.input.elems.as_ref(),
        }
    }
    /// Whether the input or any layer has per-element formats.
    pub fn has_elem_formats(&self) -> bool {
        self.input.elems.is_some() || self.layers.iter().any(|l| l.out_elems.is_some())
    }
    pub fn output_fmt(&self) -> Format {
        self.layers
            .last()
            .map(|l| l.out_fmt)
            .unwrap_or(self.input.fmt)
    }
    pub fn output_size(&self) -> usize {
        self.layers
            .last()
            .map(|l| l.n_out)
            .unwrap_or(self.input.size)
    }
}
