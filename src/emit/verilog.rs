//! Verilog-2001 from the Datapath: one line (or a few) per node, written into the top-level
//! template; ROMs become modules of their own. Every bit a node does not read is collected into
//! an `*_unused` sink, the Verilator idiom, so the output is clean under `-Wall` without waivers.

use crate::hw::control::{Control, TapSource, counter_bits};
use crate::hw::{Datapath, NodeId, Op, RomStyle, Term, rules};
use crate::quant::{Format, Overflow, Rounding, mask};
use std::collections::BTreeMap;
use std::fmt::Write;

pub struct VerilogFile {
    pub name: String,
    pub text: String,
}

struct E<'a> {
    dp: &'a Datapath,
    /// bits of each node read by some expression
    read: Vec<u128>,
    lines: Vec<String>,
    roms: BTreeMap<(Vec<i128>, u32, bool), String>,
    rom_files: Vec<VerilogFile>,
    banner: String,
    /// block-RAM group → its read ports (ROM nodes)
    groups: BTreeMap<u32, Vec<NodeId>>,
    /// some adder is an instance of the adder module
    add_module: bool,
    /// some adder has three operands (the ternary adder module is written)
    add3_module: bool,
    /// some mux is read at a binary phase (the 16:1 mux module is written)
    mux16_module: bool,
    /// how the taps and phases are made (`hw::control`)
    ctl: Control,
    /// the enable and select registers (`rules::early_enable`, `rules::select_taps`), by the
    /// taps they load from
    early_en: BTreeMap<Vec<u32>, String>,
}

/// Tap sets at least this long are written as runs and over several lines (see `E::taps`).
const LONG_TAPS: usize = 8;
/// Terms of a long OR per line.
const TERMS_PER_LINE: usize = 16;
/// Cases of a one-hot mux per line.
const MUX_CASES_PER_LINE: usize = 8;

/// A W-bit two's-complement literal.
fn lit(v: i128, w: u32) -> String {
    let m = (v as u128) & mask(w);
    format!("{w}'h{m:x}")
}

fn slit(v: i128, w: u32) -> String {
    format!("$signed({})", lit(v, w))
}

impl<'a> E<'a> {
    fn name(&self, n: NodeId) -> String {
        format!("n{}_{}", n.index(), self.dp.graph[n].label)
    }
    fn mark(&mut self, n: NodeId, m: u128) {
        self.read[n.index()] |= m;
    }
    /// `src` as a W-bit signed expression whose value is src's value modulo 2^W (for
    /// arithmetic, comparisons and assignments; see the emission rule in docs/rtl.md).
    fn ext(&mut self, src: NodeId, w: u32) -> String {
        let signed = self.dp.graph[src].signed;
        let same = w == self.dp.graph[src].width;
        let b = self.bits(src, w);
        if signed && same {
            b
        } else {
            format!("$signed({b})")
        }
    }
    /// The W bits of `src` modulo 2^W, sign- or zero-extended as its signedness says, written
    /// without `$signed()`: a name, a part-select, or a concatenation. This is the form of
    /// every port connection and concatenation element (see docs/rtl.md).
    fn bits(&mut self, src: NodeId, w: u32) -> String {
        let node = &self.dp.graph[src];
        let (sw, signed) = (node.width, node.signed);
        let nm = self.name(src);
        if w <= sw {
            self.mark(src, mask(w));
            if w == sw {
                nm
            } else {
                format!("{nm}[{}:0]", w - 1)
            }
        } else {
            self.mark(src, mask(sw));
            let fill = if signed {
                format!("{{{}{{{nm}[{}]}}}}", w - sw, sw - 1)
            } else {
                format!("{{{}{{1'b0}}}}", w - sw)
            };
            format!("{{{fill}, {nm}}}")
        }
    }
    /// The binary phase over taps [base, base + n): p when tap base + p is high (p ≥ 1), else
    /// 0 — the window counter `(base, n)` of the control block (see `hw::control`).
    fn phase_wire(&mut self, base: u32, n: u32) -> String {
        debug_assert!(self.ctl.counters.contains(&(base, n)));
        counter_name(base, n)
    }
    /// `{bit w−1, …, bit 0}` of the binary phase over taps [base, base + n): bit b is the OR of
    /// the taps whose phase has bit b set. (`base` may be −1 when phase 0 has no bits.)
    fn phase_bits(&self, base: i64, n: u32, w: u32) -> String {
        let bits: Vec<String> = (0..w)
            .rev()
            .map(|b| {
                let ts: Vec<u32> = (1..n)
                    .filter(|p| p >> b & 1 == 1)
                    .map(|p| (base + p as i64) as u32)
                    .collect();
                if ts.is_empty() {
                    "1'b0".to_string()
                } else {
                    self.taps(&ts)
                }
            })
            .collect();
        format!("{{{}}}", bits.join(", "))
    }
    fn tap(&self, t: u32) -> String {
        match self.ctl.source(t) {
            Some(TapSource::Accept) => "n_accept".into(),
            Some(TapSource::Ff { run }) => format!("{}[{t}]", run_name(run)),
            Some(TapSource::Counter { .. }) => format!("n_vt{t}"),
            None => panic!("tap {t} is read but the control plan does not make it"),
        }
    }
    /// The OR of the taps `ts`. Long sets (at least `LONG_TAPS`) are written compactly: each
    /// run of three or more consecutive taps of one flip-flop run of the valid pipe as one
    /// reduction `|n_vp[hi:lo]`, and the terms `TERMS_PER_LINE` to a line, so that no line
    /// outgrows what simulators and synthesis front ends read (Verilator 5.006 stops at 40 000
    /// preprocessor tokens on a line).
    fn taps(&self, ts: &[u32]) -> String {
        if ts.len() < LONG_TAPS {
            let v: Vec<String> = ts.iter().map(|&t| self.tap(t)).collect();
            return if v.len() == 1 {
                v[0].clone()
            } else {
                format!("({})", v.join(" | "))
            };
        }
        let mut v: Vec<String> = Vec::new();
        for (first, last) in crate::hw::rules::tap_runs(ts) {
            // split the run where the taps change source (flip-flop runs, counters)
            let mut t = first;
            while t <= last {
                match self.ctl.source(t) {
                    Some(TapSource::Ff { run }) => {
                        let hi = self
                            .ctl
                            .runs
                            .iter()
                            .find(|r| r.0 == run)
                            .map_or(t, |r| r.1)
                            .min(last);
                        if hi - t + 1 >= 3 {
                            v.push(format!("(|{}[{hi}:{t}])", run_name(run)));
                        } else {
                            v.extend((t..=hi).map(|x| self.tap(x)));
                        }
                        t = hi + 1;
                    }
                    _ => {
                        v.push(self.tap(t));
                        t += 1;
                    }
                }
            }
        }
        let lines: Vec<String> = v.chunks(TERMS_PER_LINE).map(|c| c.join(" | ")).collect();
        format!("({})", lines.join("\n        | "))
    }
    /// The control block: the valid pipe's flip-flop runs, the window counters and the taps at
    /// the ends of counted stretches (see `hw::control`).
    fn control_lines(&self) -> Vec<String> {
        let mut decl = Vec::new();
        let mut wires = Vec::new();
        let mut seq = Vec::new();
        for &(lo, hi) in &self.ctl.runs {
            let nm = run_name(lo);
            let len = hi - lo + 1;
            let src = self.tap(lo - 1);
            decl.push(format!("reg [{hi}:{lo}] {nm};"));
            let shift = if len == 1 {
                src
            } else {
                format!("{{{nm}[{}:{lo}], {src}}}", hi - 1)
            };
            seq.push(format!(
                "always @(posedge clk) begin\n        if (rst) {nm} <= {len}'d0;\n        else {nm} <= {shift};\n    end"
            ));
        }
        for &(base, n) in &self.ctl.counters {
            let nm = counter_name(base, n);
            let w = counter_bits(n);
            decl.push(format!("reg [{}:0] {nm};", w - 1));
            seq.push(format!(
                "always @(posedge clk)\n        if (rst) {nm} <= {w}'d0;\n        else if ({}) {nm} <= {w}'d1;\n        else if ({nm} == {w}'d0 || {nm} == {w}'d{}) {nm} <= {w}'d0;\n        else {nm} <= {nm} + {w}'d1;",
                self.tap(base),
                n - 1
            ));
        }
        for &(base, n) in &self.ctl.stretches {
            wires.push(format!(
                "wire n_vt{} = ({} == {}'d{});",
                base + n - 1,
                counter_name(base, n),
                counter_bits(n),
                n - 1
            ));
        }
        decl.extend(wires);
        decl.extend(seq);
        decl
    }
    fn decl(&self, n: NodeId) -> String {
        let node = &self.dp.graph[n];
        format!(
            "{}[{}:0] {}",
            if node.signed { "signed " } else { "" },
            node.width - 1,
            self.name(n)
        )
    }
    fn term(&mut self, t: &Term, w: u32) -> String {
        if t.shift >= w {
            // shifted out of the adder entirely: contributes 0 modulo 2^w, reads nothing
            return slit(0, w);
        }
        let e = self.ext(t.src, w);
        if t.shift == 0 {
            e
        } else {
            format!("({e} <<< {})", t.shift)
        }
    }

    fn node(&mut self, n: NodeId) {
        let dp = self.dp;
        let node = &dp.graph[n];
        let w = node.width;
        let nm = self.name(n);
        let d = self.decl(n);
        match &node.op {
            Op::Input { elem } => {
                let wi = dp.in_fmt.bits as usize;
                let base = elem * wi;
                match input_bits(dp, *elem) {
                    None => {
                        self.lines
                            .push(format!("wire {d} = in_data[{}:{}];", base + wi - 1, base))
                    }
                    // per-element formats: only the element's own bits are read; above them its
                    // sign (or zeros), below them zeros
                    Some((lz, sig, signed)) => {
                        let mut parts = Vec::new();
                        let (lz, sig) = (lz as usize, sig as usize);
                        if sig < wi {
                            parts.push(if signed {
                                format!("{{{}{{in_data[{}]}}}}", wi - sig, base + sig - 1)
                            } else {
                                format!("{}'d0", wi - sig)
                            });
                        }
                        parts.push(format!("in_data[{}:{}]", base + sig - 1, base + lz));
                        if lz > 0 {
                            parts.push(format!("{lz}'d0"));
                        }
                        self.lines
                            .push(format!("wire {d} = {{{}}};", parts.join(", ")));
                    }
                }
            }
            Op::Const { value } => {
                self.lines.push(format!(
                    "wire {d} = {};",
                    if node.signed {
                        slit(*value, w)
                    } else {
                        lit(*value, w)
                    }
                ));
            }
            Op::Add { .. } if dp.split_add(n).is_some() => {
                let sa = dp.split_add(n).unwrap();
                self.split_add(n, &sa);
            }
            Op::Add { terms } => {
                let mut s = String::new();
                for (i, t) in terms.iter().enumerate() {
                    let e = self.term(t, w);
                    // long sums over several lines (see `E::taps`)
                    if i > 0 && i % TERMS_PER_LINE == 0 {
                        s.push_str("\n       ");
                    }
                    match (i, t.neg) {
                        (0, false) => s.push_str(&e),
                        (0, true) => write!(s, "-{e}").unwrap(),
                        (_, false) => write!(s, " + {e}").unwrap(),
                        (_, true) => write!(s, " - {e}").unwrap(),
                    }
                }
                self.lines.push(format!("wire {d} = {s};"));
            }
            Op::Mul { a, b } => {
                let (ea, eb) = (self.ext(*a, w), self.ext(*b, w));
                self.lines.push(format!("wire {d} = {ea} * {eb};"));
            }
            Op::Gt { a, b } => {
                // both sign- or zero-extended to one signed width that holds them
                let cw = rules::gt_width(&dp.graph[*a], &dp.graph[*b]);
                let (ea, eb) = (self.ext(*a, cw), self.ext(*b, cw));
                self.lines.push(format!("wire {d} = ({eb} > {ea});"));
            }
            Op::Sel { c, t, f } => {
                let cn = self.bits(*c, 1);
                let (et, ef) = (self.bits(*t, w), self.bits(*f, w));
                self.lines.push(format!("wire {d} = {cn} ? {et} : {ef};"));
            }
            Op::Cast {
                src,
                from_frac,
                fmt,
            } => self.cast(n, *src, *from_frac, fmt),
            Op::Clamp { src, lo, hi } => {
                let cw = rules::clamp_cmp_width(dp.graph[*src].width, *lo, *hi, w);
                let x = self.ext(*src, cw);
                let mut e = x.clone();
                if let Some(h) = hi {
                    e = format!("(({x} > {}) ? {} : {e})", slit(*h, cw), slit(*h, cw));
                }
                if let Some(l) = lo {
                    e = format!("(({x} < {}) ? {} : {e})", slit(*l, cw), slit(*l, cw));
                }
                self.lines
                    .push(format!("wire signed [{}:0] {nm}_c = {e};", cw - 1));
                self.lines.push(format!("wire {d} = {nm}_c[{}:0];", w - 1));
                self.read_sink(&format!("{nm}_c"), cw, w);
            }
            Op::TableIndex { src, shift, size } => {
                let sw = dp.graph[*src].width + (!dp.graph[*src].signed) as u32;
                let half = (*size / 2) as i128;
                let (tw, cw) = rules::table_index_widths(sw, *shift, *size);
                // t = trunc_toward_zero(x · 2^shift)
                let t = if *shift >= 0 {
                    let x = self.ext(*src, tw);
                    let e = if *shift == 0 {
                        x
                    } else {
                        format!("({x} <<< {shift})")
                    };
                    self.lines
                        .push(format!("wire signed [{}:0] {nm}_t = {e};", tw - 1));
                    format!("{nm}_t")
                } else {
                    let dsh = (-*shift) as u32;
                    if dsh >= sw {
                        self.lines
                            .push(format!("wire signed [1:0] {nm}_t = {};", slit(0, 2)));
                        format!("{nm}_t")
                    } else if size.is_power_of_two()
                        && *size >= 4
                        && sw - 1 - dsh > size.trailing_zeros()
                    {
                        // The clamps compare x itself with the first value beyond each end
                        // (t < −size/2 ⟺ x ≤ −(size/2 + 1)·2^d, t > size/2 − 1 ⟺ x ≥
                        // size/2·2^d), in parallel with the rounding increment, and the offset
                        // by size/2 of an in-range t is its top index bit inverted: one carry
                        // chain and a LUT level between x and the address, not three. (For
                        // sources with few bits above the index, the form below is as fast and
                        // ABC folds it into fewer LUTs.)
                        let x = self.ext(*src, sw);
                        self.lines
                            .push(format!("wire signed [{}:0] {nm}_x = {x};", sw - 1));
                        let k = size.trailing_zeros();
                        let xlo = -(1i128 << (sw - 1));
                        let xhi = (1i128 << (sw - 1)) - 1;
                        let c_lo = (half + 1).checked_shl(dsh).map(|v| -v);
                        let c_hi = half.checked_shl(dsh);
                        let lo = match c_lo {
                            Some(c) if c >= xlo => format!("({nm}_x <= {})", slit(c, sw)),
                            _ => "1'b0".into(),
                        };
                        let hi = match c_hi {
                            Some(c) if c <= xhi => format!("({nm}_x >= {})", slit(c, sw)),
                            _ => "1'b0".into(),
                        };
                        // the k low bits of t (x has more than k bits above d besides its
                        // sign): toward zero is floor((x + 2^d − 1) / 2^d) when x is negative,
                        // the sign copied into the d low bits of the addend (a LUT level and a
                        // carry chain; an OR of the dropped bits as the increment would be one
                        // more LUT level before the chain)
                        self.lines.push(format!(
                            "wire [{}:0] {nm}_s = {nm}_x[{}:0] + {{{}'d0, {{{dsh}{{{nm}_x[{}]}}}}}};",
                            dsh + k - 1,
                            dsh + k - 1,
                            k,
                            sw - 1
                        ));
                        self.lines.push(format!(
                            "wire [{}:0] {nm}_t = {nm}_s[{}:{dsh}];",
                            k - 1,
                            dsh + k - 1
                        ));
                        self.lines.push(format!(
                            "wire {nm}_s_unused = &{{1'b0, {nm}_s[{}:0]}};",
                            dsh - 1
                        ));
                        let inv = if k >= 2 {
                            format!("{{~{nm}_t[{}], {nm}_t[{}:0]}}", k - 1, k - 2)
                        } else {
                            format!("~{nm}_t")
                        };
                        self.lines.push(format!(
                            "wire [{}:0] {nm}_i = {lo} ? {k}'d0 : {hi} ? {k}'d{} : {inv};",
                            k - 1,
                            size - 1
                        ));
                        if w == k {
                            self.lines.push(format!("wire {d} = {nm}_i;"));
                        } else if w < k {
                            self.lines.push(format!("wire {d} = {nm}_i[{}:0];", w - 1));
                            self.read_sink(&format!("{nm}_i"), k, w);
                        } else {
                            self.lines
                                .push(format!("wire {d} = {{{}'d0, {nm}_i}};", w - k));
                        }
                        return;
                    } else {
                        let x = self.ext(*src, sw);
                        self.lines
                            .push(format!("wire signed [{}:0] {nm}_x = {x};", sw - 1));
                        // (toward zero as above: the sign in the d low bits of the addend)
                        self.lines.push(format!(
                            "wire signed [{sw}:0] {nm}_s = $signed({{{nm}_x[{}], {nm}_x}}) + $signed({{{}'d0, {{{dsh}{{{nm}_x[{}]}}}}}});",
                            sw - 1,
                            sw + 1 - dsh,
                            sw - 1
                        ));
                        self.lines.push(format!(
                            "wire signed [{}:0] {nm}_t = {nm}_s[{sw}:{dsh}];",
                            tw - 1
                        ));
                        self.lines.push(format!(
                            "wire {nm}_s_unused = &{{1'b0, {nm}_s[{}:0]}};",
                            dsh - 1
                        ));
                        format!("{nm}_t")
                    }
                };
                self.lines.push(format!(
                    "wire signed [{}:0] {nm}_w = {};",
                    cw - 1,
                    ext_expr(&t, tw, cw)
                ));
                self.lines.push(format!(
                    "wire signed [{}:0] {nm}_i = ({nm}_w < {}) ? {} : ({nm}_w > {}) ? {} : {nm}_w + {};",
                    cw - 1,
                    slit(-half, cw),
                    slit(0, cw),
                    slit(half - 1, cw),
                    slit(*size as i128 - 1, cw),
                    slit(half, cw)
                ));
                self.lines.push(format!("wire {d} = {nm}_i[{}:0];", w - 1));
                self.read_sink(&format!("{nm}_i"), cw, w);
            }
            Op::RangeIndex { src, lo, hi } => {
                let cw = rules::range_index_width(dp.graph[*src].width, *lo, *hi);
                let x = self.ext(*src, cw);
                self.lines
                    .push(format!("wire signed [{}:0] {nm}_x = {x};", cw - 1));
                self.lines.push(format!(
                    "wire signed [{}:0] {nm}_i = ({nm}_x < {}) ? {} : ({nm}_x > {}) ? {} : {nm}_x - {};",
                    cw - 1,
                    slit(*lo, cw),
                    slit(0, cw),
                    slit(*hi, cw),
                    slit(hi - lo, cw),
                    slit(*lo, cw)
                ));
                self.lines.push(format!("wire {d} = {nm}_i[{}:0];", w - 1));
                self.read_sink(&format!("{nm}_i"), cw, w);
            }
            Op::Phase { base, n } if dp.phase_counted(*n) => {
                // the window counter (base, n), cut or extended to the node's width
                let c = counter_name(*base, *n);
                let cw = counter_bits(*n);
                let e = match w.cmp(&cw) {
                    std::cmp::Ordering::Equal => c,
                    std::cmp::Ordering::Less => format!("{c}[{}:0]", w - 1),
                    std::cmp::Ordering::Greater => format!("{{{}'d0, {c}}}", w - cw),
                };
                self.lines.push(format!("wire {d} = {e};"));
            }
            Op::Phase { base, n } => {
                let bits = self.phase_bits(*base as i64, *n, w);
                self.lines.push(format!("wire {d} = {bits};"));
            }
            Op::Mux { cases, .. } if dp.mux_window(n).is_some() => {
                let (base, len) = dp.mux_window(n).unwrap();
                let ph = self.phase_wire(base, len);
                let mut table = vec![None; len as usize];
                for (ts, s) in cases {
                    for &t in ts {
                        table[(t - base) as usize] = Some(*s);
                    }
                }
                // groups of 16 entries through the design's 16:1 mux module (LUT6 + MUXF7 +
                // MUXF8 per bit), the groups' outputs selected by the phase's upper bits
                let pw = 32 - (len - 1).leading_zeros();
                let lo4 = if pw >= 4 {
                    format!("{ph}[3:0]")
                } else {
                    format!("{{{}'b0, {ph}}}", 4 - pw)
                };
                let ng = len.div_ceil(16) as usize;
                let mut groups = Vec::new();
                for g in 0..ng {
                    let ent: Vec<Option<NodeId>> = (0..16)
                        .map(|k| table.get(16 * g + k).copied().flatten())
                        .collect();
                    if ent.iter().all(|e| e.is_none()) {
                        groups.push(lit(0, w));
                        continue;
                    }
                    let mut parts = Vec::new();
                    for e in ent.iter().rev() {
                        parts.push(match e {
                            Some(s) => self.bits(*s, w),
                            None => lit(0, w),
                        });
                    }
                    self.mux16_module = true;
                    let gname = format!("{nm}_g{g}");
                    self.lines.push(format!("wire [{}:0] {gname};", w - 1));
                    self.lines.push(format!(
                        "{}_mux16 #(.W({w})) u_{gname} (.s({lo4}), .d({{{}}}), .y({gname}));",
                        self.dp.name,
                        parts.join(", ")
                    ));
                    groups.push(gname);
                }
                if ng == 1 {
                    self.lines.push(format!("wire {d} = {};", groups[0]));
                } else if ng > 4 {
                    // more than four groups: a second 16:1 mux on the phase's bits [7:4]
                    let hi4 = if pw >= 8 {
                        format!("{ph}[7:4]")
                    } else {
                        format!("{{{}'b0, {ph}[{}:4]}}", 8 - pw, pw - 1)
                    };
                    while groups.len() < 16 {
                        groups.push(lit(0, w));
                    }
                    groups.reverse();
                    self.mux16_module = true;
                    self.lines.push(format!("wire {d};"));
                    self.lines.push(format!(
                        "{}_mux16 #(.W({w})) u_{nm}_top (.s({hi4}), .d({{{}}}), .y({nm}));",
                        self.dp.name,
                        groups.join(", ")
                    ));
                } else {
                    groups.reverse();
                    self.lines.push(format!(
                        "wire [{}:0] {nm}_gt = {{{}}};",
                        ng as u32 * w - 1,
                        groups.join(", ")
                    ));
                    self.lines.push(format!(
                        "wire {d} = {nm}_gt[{ph}[{}:4] * {w} +: {w}];",
                        pw - 1
                    ));
                }
            }
            Op::Mux {
                cases,
                default: Some(dflt),
            } if cases.is_empty() => {
                let e = self.bits(*dflt, w);
                self.lines.push(format!("wire {d} = {e};"));
            }
            Op::Mux { cases, default } => {
                let mut parts = Vec::new();
                // a bit-level selection: the cases' bits (docs/rtl.md)
                for (j, (ts, s)) in cases.iter().enumerate() {
                    let e = self.bits(*s, w);
                    let sel = self.select(n, ts, &format!("s{j}"));
                    parts.push(format!("({{{w}{{{sel}}}}} & {e})"));
                }
                if let Some(dflt) = default {
                    let all: Vec<u32> = cases.iter().flat_map(|c| c.0.iter().copied()).collect();
                    let e = self.bits(*dflt, w);
                    let sel = self.select(n, &all, "sd");
                    parts.push(format!("({{{w}{{~{sel}}}}} & {e})"));
                }
                // long case lists over several lines (see `E::taps`)
                let sep = if parts.len() > MUX_CASES_PER_LINE {
                    " |\n        "
                } else {
                    " | "
                };
                let lines: Vec<String> = parts
                    .chunks(MUX_CASES_PER_LINE)
                    .map(|c| c.join(" | "))
                    .collect();
                self.lines.push(format!("wire {d} = {};", lines.join(sep)));
            }
            Op::Rom { group: Some(g), .. } => {
                let ports: Vec<NodeId> = self.groups.get(g).cloned().unwrap_or_default();
                self.lines.push(format!("wire {d};"));
                if ports.len() == 2 && ports[0] == n {
                    let (a, b2) = (ports[0], ports[1]);
                    let (
                        Op::Rom {
                            addr: aa,
                            data,
                            en: ea,
                            ..
                        },
                        Op::Rom {
                            addr: ab, en: eb, ..
                        },
                    ) = (&dp.graph[a].op, &dp.graph[b2].op)
                    else {
                        unreachable!()
                    };
                    let module = self.rom_module_dp(data, w);
                    for ad in [*aa, *ab] {
                        let aw = dp.graph[ad].width;
                        self.mark(ad, mask(aw));
                    }
                    let (ena, enb) = (self.enable(a, ea), self.enable(b2, eb));
                    self.lines.push(format!(
                        "{module} u_{nm} (.clk(clk), .en_a({ena}), .addr_a({}), .q_a({nm}), .en_b({enb}), .addr_b({}), .q_b({}));",
                        self.name(*aa),
                        self.name(*ab),
                        self.name(b2)
                    ));
                } else if ports.len() == 1 {
                    let Op::Rom {
                        addr,
                        data,
                        en,
                        style,
                        ..
                    } = &node.op
                    else {
                        unreachable!()
                    };
                    self.single_rom(n, *addr, data, en, *style, false);
                }
            }
            Op::Rom {
                addr,
                data,
                en,
                style,
                group: None,
            } => {
                self.single_rom(n, *addr, data, en, *style, true);
            }
            Op::Reg { src, en } => {
                // a relu before the register is its clear (`rules::relu_fold`)
                let fold = rules::relu_fold(dp, n).map(|(x, _)| x);
                let e = self.ext(fold.unwrap_or(*src), w);
                let neg = fold.map(|x| {
                    let sb = dp.graph[x].width - 1;
                    self.mark(x, 1u128 << sb);
                    format!("{}[{sb}]", self.name(x))
                });
                self.lines.push(format!("reg {d};"));
                let en = en.as_ref().map(|_| self.enable(n, en));
                let mut clear: Vec<String> = Vec::new();
                if rules::reg_cleared(dp, n) {
                    clear.push("rst".into());
                }
                match (&neg, &en) {
                    (Some(s), Some(en)) => clear.push(format!("({en} & {s})")),
                    (Some(s), None) => clear.push(s.clone()),
                    _ => {}
                }
                let clear = if clear.is_empty() {
                    String::new()
                } else {
                    format!("if ({}) {nm} <= {w}'d0; else ", clear.join(" | "))
                };
                match en {
                    Some(en) => self.lines.push(format!(
                        "always @(posedge clk) {clear}if ({en}) {nm} <= {e};"
                    )),
                    None => self
                        .lines
                        .push(format!("always @(posedge clk) {clear}{nm} <= {e};")),
                }
            }
        }
    }

    /// The enable of ROM or register `n` (enable taps `en`): the OR of its taps, or the
    /// register of `rules::early_enable` (one per distinct tap set) loaded with the taps a cycle
    /// earlier.
    fn enable(&mut self, n: NodeId, en: &Option<Vec<u32>>) -> String {
        match rules::early_enable(&self.dp.graph[n].op) {
            Some(e) => self.early_reg(n, e, "en"),
            None => en
                .as_ref()
                .map(|t| self.taps(t))
                .unwrap_or_else(|| "1'b1".into()),
        }
    }

    /// The select of mux `n` that is the OR of the taps `ts` (`rules::select_taps`).
    fn select(&mut self, n: NodeId, ts: &[u32], tag: &str) -> String {
        match rules::select_taps(ts) {
            (e, true) => self.early_reg(n, e, tag),
            (t, false) => self.taps(&t),
        }
    }

    /// The flip-flop loaded with the OR of the taps `e` (one per distinct tap set; named after
    /// node `n` and `tag` where it is first written).
    fn early_reg(&mut self, n: NodeId, e: Vec<u32>, tag: &str) -> String {
        if let Some(r) = self.early_en.get(&e) {
            return r.clone();
        }
        let r = format!("{}_{tag}", self.name(n));
        self.lines.push(format!("reg {r};"));
        self.lines.push(format!(
            "always @(posedge clk) if (rst) {r} <= 1'b0; else {r} <= {};",
            self.taps(&e)
        ));
        self.early_en.insert(e, r.clone());
        r
    }

    fn single_rom(
        &mut self,
        n: NodeId,
        addr: NodeId,
        data: &[i128],
        en: &Option<Vec<u32>>,
        style: RomStyle,
        declare: bool,
    ) {
        let dp = self.dp;
        let w = dp.graph[n].width;
        let nm = self.name(n);
        let d = self.decl(n);
        // (a ROM read at a phase's address holds a time-shared unit's constants: weights,
        // select codes)
        // (the blocks of a pipelined ROM read the low bits of a phase)
        let by_phase = match &dp.graph[addr].op {
            Op::Phase { .. } => true,
            Op::Cast { src, .. } => matches!(dp.graph[*src].op, Op::Phase { .. }),
            _ => false,
        };
        let module = self.rom_module(data, w, style, by_phase);
        let aw = dp.graph[addr].width;
        self.mark(addr, mask(aw));
        let en = self.enable(n, en);
        if declare {
            self.lines.push(format!("wire {d};"));
        }
        self.lines.push(format!(
            "{module} u_{nm} (.clk(clk), .en({en}), .addr({}), .q({nm}));",
            self.name(addr)
        ));
    }

    /// `src · 2^sh` (floor) modulo 2^W as W bits in the form of a port connection (a name, a
    /// part-select, a literal or a concatenation; `tag` names a helper wire).
    fn shifted(&mut self, n: NodeId, tag: &str, src: NodeId, sh: i64, w: u32) -> String {
        if sh >= w as i64 {
            return format!("{w}'d0");
        }
        if sh >= 0 {
            let sh = sh as u32;
            let e = self.bits(src, w - sh);
            return if sh == 0 {
                e
            } else {
                format!("{{{e}, {sh}'d0}}")
            };
        }
        let d = (-sh) as u32;
        let x = self.bits(src, w + d);
        let wire = format!("{}_{tag}", self.name(n));
        self.lines
            .push(format!("wire [{}:0] {wire} = {x};", w + d - 1));
        self.sink(&wire, d - 1, 0);
        format!("{wire}[{}:{d}]", w + d - 1)
    }

    /// A two-operand adder as an instance of the adder module (see `hw::SplitAdd`).
    fn split_add(&mut self, n: NodeId, sa: &crate::hw::SplitAdd) {
        let w = self.dp.graph[n].width;
        let nm = self.name(n);
        let d = self.decl(n);
        let k = sa.low;
        let aw = w - k;
        let a = self.shifted(n, "sa", sa.a.src, sa.a.shift as i64 - k as i64, aw);
        let b = self.shifted(n, "sb", sa.b.src, sa.b.shift as i64 - k as i64, aw);
        self.add_module = true;
        self.lines.push(format!("wire [{}:0] {nm}_h;", aw - 1));
        if let Some(c) = &sa.c {
            let c = self.shifted(n, "sc", c.src, c.shift as i64 - k as i64, aw);
            self.add3_module = true;
            self.lines.push(format!(
                "{}_add3 #(.W({aw}), .SUB({})) u_{nm} (.a({a}), .b({b}), .c({c}), .s({nm}_h));",
                self.dp.name, sa.sub as u32
            ));
        } else {
            self.lines.push(format!(
                "{}_add #(.W({aw}), .SUB({})) u_{nm} (.a({a}), .b({b}), .s({nm}_h));",
                self.dp.name, sa.sub as u32
            ));
        }
        if k == 0 {
            self.lines.push(format!("wire {d} = {nm}_h;"));
        } else {
            let lo = if sa.a.shift >= k {
                format!("{k}'d0")
            } else {
                self.shifted(n, "sl", sa.a.src, sa.a.shift as i64, k)
            };
            self.lines.push(format!("wire {d} = {{{nm}_h, {lo}}};"));
        }
    }

    /// Sink for the high bits [width-1:used] of a helper wire that are not read.
    fn read_sink(&mut self, wire: &str, width: u32, used: u32) {
        if used < width {
            self.sink(wire, width - 1, used);
        }
    }
    fn sink(&mut self, wire: &str, hi: u32, lo: u32) {
        self.lines.push(format!(
            "wire {wire}_unused = &{{1'b0, {wire}[{hi}:{lo}]}};"
        ));
    }

    /// cast_fmt of src (a code with `from_frac` fractional bits) in logic.
    fn cast(&mut self, n: NodeId, src: NodeId, from_frac: i32, fmt: &Format) {
        let dp = self.dp;
        let nm = self.name(n);
        let d = self.decl(n);
        let s = &dp.graph[src];
        let wx = s.width + (!s.signed) as u32; // signed view
        let dsh = from_frac - fmt.frac();
        let b = fmt.bits;
        // step 1: q = round(x) on fmt's grid, signed, width wq
        let wq;
        if dsh <= 0 {
            let sh = (-dsh) as u32;
            wq = wx + sh;
            let x = self.ext(src, wq);
            self.lines.push(format!(
                "wire signed [{}:0] {nm}_q = {};",
                wq - 1,
                if sh == 0 { x } else { format!("{x} <<< {sh}") }
            ));
        } else {
            let dd = dsh as u32;
            let wxe = wx.max(dd + 1);
            let x = self.ext(src, wxe);
            self.lines
                .push(format!("wire signed [{}:0] {nm}_x = {x};", wxe - 1));
            let fl = format!("{nm}_x[{}:{dd}]", wxe - 1);
            let half = format!("{nm}_x[{}]", dd - 1);
            let rest = if dd >= 2 {
                format!("(|{nm}_x[{}:0])", dd - 2)
            } else {
                "1'b0".into()
            };
            let neg = format!("{nm}_x[{}]", wxe - 1);
            let lsb = format!("{nm}_x[{dd}]");
            let inc = match fmt.rounding {
                Rounding::Trn => None,
                Rounding::TrnZero => Some(format!("{neg} & ({half} | {rest})")),
                Rounding::Rnd => Some(half.clone()),
                Rounding::RndZero => Some(format!("{half} & ({rest} | {neg})")),
                Rounding::RndInf => Some(format!("{half} & ({rest} | ~{neg})")),
                Rounding::RndMinInf => Some(format!("{half} & {rest}")),
                Rounding::RndConv => Some(format!("{half} & ({rest} | {lsb})")),
            };
            let wfl = wxe - dd;
            match inc {
                None => {
                    wq = wfl;
                    self.lines.push(format!(
                        "wire signed [{}:0] {nm}_q = $signed({fl});",
                        wq - 1
                    ));
                    self.sink(&format!("{nm}_x"), dd - 1, 0);
                }
                Some(inc) => {
                    if fmt.rounding == Rounding::Rnd && dd >= 2 {
                        self.sink(&format!("{nm}_x"), dd - 2, 0);
                    }
                    wq = wfl + 1;
                    self.lines.push(format!(
                        "wire signed [{}:0] {nm}_q = $signed({{{neg}, {fl}}}) + $signed({{{}'d0, {inc}}});",
                        wq - 1,
                        wq - 1
                    ));
                }
            }
        }
        // step 2: fit into fmt's range
        let low = if wq >= b {
            format!("{nm}_q[{}:0]", b - 1)
        } else {
            ext_expr(&format!("{nm}_q"), wq, b)
        };
        let qneg = format!("{nm}_q[{}]", wq - 1);
        let ovf: Option<String> = if fmt.signed {
            if wq > b {
                Some(format!(
                    "~((&{nm}_q[{}:{}]) | ~(|{nm}_q[{}:{}]))",
                    wq - 1,
                    b - 1,
                    wq - 1,
                    b - 1
                ))
            } else {
                None
            }
        } else if wq > b {
            Some(format!("(|{nm}_q[{}:{b}])", wq - 1))
        } else {
            Some(qneg.clone())
        };
        let (mn, mx) = (fmt.min_raw(), fmt.max_raw());
        let lv = |v: i128| lit(v, b);
        let expr = match (ovf, fmt.overflow) {
            (None, Overflow::SatSym) if fmt.signed && b >= 2 => {
                format!("({low} == {}) ? {} : {low}", lv(mn), lv(-mx))
            }
            (None, _) => low.clone(),
            (Some(_), Overflow::Wrap) => low.clone(),
            (Some(o), Overflow::Sat) => {
                format!("({o}) ? ({qneg} ? {} : {}) : {low}", lv(mn), lv(mx))
            }
            (Some(o), Overflow::SatZero) => format!("({o}) ? {} : {low}", lv(0)),
            (Some(o), Overflow::SatSym) => {
                if fmt.signed && b >= 2 {
                    format!(
                        "({o}) ? ({qneg} ? {} : {}) : (({low} == {}) ? {} : {low})",
                        lv(-mx),
                        lv(mx),
                        lv(mn),
                        lv(-mx)
                    )
                } else {
                    format!("({o}) ? ({qneg} ? {} : {}) : {low}", lv(mn), lv(mx))
                }
            }
        };
        self.lines.push(format!("wire {d} = {expr};"));
        // with wrap, the bits above the format are dropped unread
        if fmt.overflow == Overflow::Wrap && wq > b {
            self.read_sink(&format!("{nm}_q"), wq, b);
        }
    }

    /// A dual-port block ROM module (two read ports of one block RAM).
    fn rom_module_dp(&mut self, data: &[i128], w: u32) -> String {
        self.rom_file(data, w, RomStyle::Block, true, false)
    }

    fn rom_module(&mut self, data: &[i128], w: u32, style: RomStyle, by_phase: bool) -> String {
        self.rom_file(data, w, style, false, by_phase)
    }

    /// Writes (once per distinct content) the module of a ROM and returns its name (`by_phase`:
    /// it is read at a phase's address).
    fn rom_file(
        &mut self,
        data: &[i128],
        w: u32,
        style: RomStyle,
        dual: bool,
        by_phase: bool,
    ) -> String {
        let key = (
            data.to_vec(),
            w + if dual { 1000 } else { 0 },
            style == RomStyle::Block,
        );
        if let Some(m) = self.roms.get(&key) {
            return m.clone();
        }
        let name = format!(
            "{}_rom{}{}",
            self.dp.name,
            self.roms.len(),
            if dual { "_dp" } else { "" }
        );
        let entries = data.len();
        let addr_bits = (usize::BITS - (entries.max(2) - 1).leading_zeros()).max(1);
        let mut ctx = tera::Context::new();
        ctx.insert("banner", &self.banner);
        ctx.insert("name", &name);
        ctx.insert("entries", &entries);
        ctx.insert("width", &w);
        ctx.insert("addr_bits", &addr_bits);
        ctx.insert(
            "style",
            if style == RomStyle::Block {
                "block"
            } else {
                "distributed"
            },
        );
        ctx.insert(
            "yosys_style",
            if style == RomStyle::Block {
                "block"
            } else {
                "logic"
            },
        );
        ctx.insert(
            "purpose",
            if by_phase {
                "constants by phase"
            } else if data.len() <= 64 {
                "constants"
            } else {
                "activation table"
            },
        );
        let d: Vec<String> = data.iter().map(|&v| lit(v, w)).collect();
        ctx.insert("data", &d);
        let text = if dual {
            super::render(
                "rom_dp.v",
                include_str!("../../templates/rom_dp.v.tera"),
                &ctx,
            )
        } else {
            super::render("rom.v", include_str!("../../templates/rom.v.tera"), &ctx)
        };
        self.rom_files.push(VerilogFile {
            name: format!("{name}.v"),
            text,
        });
        self.roms.insert(key, name.clone());
        name
    }
}

/// The register of the valid pipe's flip-flop run that starts at tap `lo`.
fn run_name(lo: u32) -> String {
    if lo == 1 {
        "n_vp".into()
    } else {
        format!("n_vp{lo}")
    }
}

/// The register of the window counter `(base, n)`.
/// Which bits of input element `elem` can be set, from what the datapath knows of them
/// (`input_facts`: per-element formats): (lowest, one past the highest, signed); None when the
/// element is read whole.
fn input_bits(dp: &Datapath, elem: usize) -> Option<(u32, u32, bool)> {
    let f = (*dp.input_facts.get(elem)?)?;
    let w = dp.in_fmt.bits;
    let sig = f.sig.min(w);
    (f.lz < sig && (f.lz > 0 || sig < w)).then_some((f.lz, sig, !f.hz))
}

fn counter_name(base: u32, n: u32) -> String {
    format!("n_ph{base}_{n}")
}

/// Sign-extends (or truncates) a signed expression of width `from` to `to` bits.
fn ext_expr(e: &str, from: u32, to: u32) -> String {
    if to == from {
        e.to_string()
    } else if to < from {
        format!("$signed({e}[{}:0])", to - 1)
    } else {
        format!("$signed({{{{{}{{{e}[{}]}}}}, {e}}})", to - from, from - 1)
    }
}

/// Emits the top module and the ROM modules.
pub fn emit(dp: &Datapath, banner: &str, hash: &str, part: &str) -> Vec<VerilogFile> {
    let mut e = E {
        dp,
        read: vec![0; dp.graph.node_count()],
        lines: vec![],
        roms: BTreeMap::new(),
        rom_files: vec![],
        banner: banner.to_string(),
        groups: BTreeMap::new(),
        add_module: false,
        add3_module: false,
        mux16_module: false,
        ctl: dp.control(),
        early_en: BTreeMap::new(),
    };
    for n in dp.graph.node_indices() {
        if let Op::Rom { group: Some(g), .. } = &dp.graph[n].op {
            e.groups.entry(*g).or_default().push(n);
        }
    }
    // nodes in index order (the builder adds them in dataflow order; Verilog does not care)
    for n in dp.graph.node_indices() {
        e.node(n);
    }
    let w_out = dp.out_fmt.bits;
    let mut outs = Vec::new();
    for &o in dp.outputs.iter().rev() {
        e.mark(o, mask(w_out));
        outs.push(e.name(o));
    }
    let out_concat = if outs.len() == 1 {
        outs[0].clone()
    } else {
        format!("{{{}}}", outs.join(", "))
    };
    // unused sinks for node bits nobody reads
    let mut sinks = Vec::new();
    for n in dp.graph.node_indices() {
        let w = dp.graph[n].width;
        let unread = !e.read[n.index()] & mask(w);
        if unread != 0 {
            let bits: Vec<String> = (0..w)
                .rev()
                .filter(|b| unread >> b & 1 == 1)
                .map(|b| format!("{}[{b}]", e.name(n)))
                .collect();
            sinks.push(format!(
                "wire {}_unused = &{{1'b0, {}}};",
                e.name(n),
                bits.join(", ")
            ));
        }
    }
    // input bits that no node reads (inputs nobody uses)
    let wi = dp.in_fmt.bits as usize;
    let read_inputs: Vec<usize> = dp
        .graph
        .node_weights()
        .filter_map(|n| {
            if let Op::Input { elem } = n.op {
                Some(elem)
            } else {
                None
            }
        })
        .collect();
    let mut unused_in: Vec<String> = (0..dp.n_in)
        .filter(|i| !read_inputs.contains(i))
        .map(|i| format!("in_data[{}:{}]", i * wi + wi - 1, i * wi))
        .collect();
    // the bits of a read per-element input outside its own format
    for &i in &read_inputs {
        if let Some((lz, sig, _)) = input_bits(dp, i) {
            let (lz, sig, base) = (lz as usize, sig as usize, i * wi);
            if sig < wi {
                unused_in.push(format!("in_data[{}:{}]", base + wi - 1, base + sig));
            }
            if lz > 0 {
                unused_in.push(format!("in_data[{}:{}]", base + lz - 1, base));
            }
        }
    }
    if !unused_in.is_empty() {
        sinks.push(format!(
            "wire n_in_data_unused = &{{1'b0, {}}};",
            unused_in.join(", ")
        ));
    }
    let mut lines = std::mem::take(&mut e.lines);
    lines.extend(sinks);
    // control: valid pipe, counters, in_ready and out_valid
    let lat = dp.latency;
    let control = e.control_lines();
    let in_ready = if dp.ii <= 1 {
        "~rst".to_string()
    } else if e.ctl.ready_counter {
        format!(
            "~rst & ({} == {}'d0)",
            counter_name(0, dp.ii),
            counter_bits(dp.ii)
        )
    } else if e.ctl.source(dp.ii - 1) == Some(TapSource::Ff { run: 1 }) {
        format!("~rst & ~(|n_vp[{}:1])", dp.ii - 1)
    } else {
        let ts: Vec<u32> = (1..dp.ii).collect();
        format!("~rst & ~{}", e.taps(&ts))
    };
    let out_valid_src = e.tap(lat - 1);
    let mut ctx = tera::Context::new();
    ctx.insert("banner", banner);
    ctx.insert("model", &dp.name);
    ctx.insert("hash", hash);
    ctx.insert("part", part);
    ctx.insert("clock_mhz", &format!("{}", dp.clock_mhz));
    ctx.insert("latency", &lat);
    ctx.insert("ii", &dp.ii);
    ctx.insert("n_in", &dp.n_in);
    ctx.insert("w_in", &dp.in_fmt.bits);
    ctx.insert("in_fmt", &dp.in_fmt.to_string());
    ctx.insert("n_out", &dp.n_out);
    ctx.insert("w_out", &w_out);
    ctx.insert("out_fmt", &dp.out_fmt.to_string());
    ctx.insert("name", &dp.name);
    ctx.insert("control", &control);
    ctx.insert("in_ready", &in_ready);
    ctx.insert("out_valid_src", &out_valid_src);
    ctx.insert("lines", &lines);
    ctx.insert("out_concat", &out_concat);
    let top = super::render("top.v", include_str!("../../templates/top.v.tera"), &ctx);
    let mut files = vec![VerilogFile {
        name: format!("{}.v", dp.name),
        text: top,
    }];
    // the adder modules the design instantiates (each `<name>_<suffix>.v`)
    let adders = [
        (
            e.add_module,
            "add",
            include_str!("../../templates/add.v.tera"),
        ),
        (
            e.add3_module,
            "add3",
            include_str!("../../templates/add3.v.tera"),
        ),
        (
            e.mux16_module,
            "mux16",
            include_str!("../../templates/mux16.v.tera"),
        ),
    ];
    for (used, suffix, template) in adders {
        if !used {
            continue;
        }
        let mut ctx = tera::Context::new();
        ctx.insert("banner", banner);
        ctx.insert("name", &format!("{}_{suffix}", dp.name));
        files.push(VerilogFile {
            name: format!("{}_{suffix}.v", dp.name),
            text: super::render(&format!("{suffix}.v"), template, &ctx),
        });
    }
    files.extend(e.rom_files);
    files
}
