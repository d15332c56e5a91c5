//! Resource and latency estimate, read off the Datapath node by node with the target's cost
//! model. Calibrated against Yosys `synth_xilinx` for 7-series (see docs/estimates.md).

use crate::hw::{Datapath, Op, RomStyle};
use crate::target::Device;
use serde::Serialize;

#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Resources {
    pub lut: u64,
    pub ff: u64,
    pub dsp: u64,
    pub bram18: u64,
    pub lutram: u64,
}

impl Resources {
    pub fn add(&mut self, o: &Resources) {
        self.lut += o.lut;
        self.ff += o.ff;
        self.dsp += o.dsp;
        self.bram18 += o.bram18;
        self.lutram += o.lutram;
    }
}

/// BRAM18 blocks for a ROM of `n` entries × `w` bits (aspect ratios 16K×1 … 512×36).
pub fn bram18_for(n: usize, w: u32) -> u64 {
    let shapes: [(usize, u32); 6] = [
        (16384, 1),
        (8192, 2),
        (4096, 4),
        (2048, 9),
        (1024, 18),
        (512, 36),
    ];
    shapes
        .iter()
        .map(|&(d, bw)| (n.div_ceil(d) as u64) * (w.div_ceil(bw) as u64))
        .min()
        .unwrap_or(1)
}

/// LUTs of a ROM built from logic: 64 entries per LUT6 and bit, F7/F8 muxes for 256, then a
/// LUT per 4:1 beyond.
pub fn rom_luts(n: usize, w: u32) -> u64 {
    let l6 = n.div_ceil(64) as u64;
    let tree = if n > 256 {
        (n.div_ceil(256) as u64)
            .saturating_sub(1)
            .div_ceil(3)
            .max(1)
    } else {
        0
    };
    (l6 + tree) * w as u64
}

/// The estimate per layer (index = model layer; the last entry is the top level: input capture,
/// valid pipe).
pub fn estimate(dp: &Datapath, dev: &Device) -> (Resources, Vec<Resources>) {
    let nl = dp.layers.len();
    let mut per = vec![Resources::default(); nl + 1];
    let mut seen_groups = std::collections::HashSet::new();
    for n in dp.graph.node_indices() {
        let node = &dp.graph[n];
        let r = &mut per[node.layer.unwrap_or(nl)];
        let w = node.width as u64;
        match &node.op {
            Op::Input { .. } | Op::Const { .. } => {}
            Op::Add { terms } => {
                let consts = terms
                    .iter()
                    .filter(|t| matches!(dp.graph[t.src].op, Op::Const { .. }))
                    .count();
                if terms.len() >= 2 {
                    // one LUT per result bit (carry chain); a constant addend is folded in
                    let _ = consts;
                    r.lut += w;
                } else if terms.len() == 1 && terms[0].neg {
                    r.lut += w;
                }
            }
            Op::Mul { a, b } => {
                let (wa, wb) = (dp.graph[*a].width, dp.graph[*b].width);
                let (big, small) = (wa.max(wb), wa.min(wb));
                r.dsp += (big.div_ceil(dev.dsp_a) * small.div_ceil(dev.dsp_b)) as u64;
            }
            Op::Cast {
                src,
                from_frac,
                fmt,
            } => {
                let s = &dp.graph[*src];
                let drop = from_frac - fmt.frac();
                let rounds = drop > 0 && fmt.rounding != crate::quant::Rounding::Trn;
                let wq =
                    (s.width as i64 - drop.max(0) as i64 + (-drop).max(0) as i64 + rounds as i64)
                        .max(1) as u64;
                if rounds {
                    r.lut += wq;
                }
                if fmt.overflow != crate::quant::Overflow::Wrap && wq > fmt.bits as u64 {
                    r.lut += fmt.bits as u64 + (wq - fmt.bits as u64).div_ceil(3);
                }
            }
            Op::Clamp { .. } => r.lut += 2 * w,
            Op::TableIndex { src, .. } | Op::RangeIndex { src, .. } => {
                r.lut += dp.graph[*src].width as u64 + w
            }
            Op::Phase { n, .. } => {
                // bit b is the OR of the taps whose phase has bit b set
                for b in 0..node.width {
                    let k = (0..*n).filter(|p| p >> b & 1 == 1).count() as u64;
                    r.lut += k.div_ceil(6);
                }
            }
            Op::Mux { cases, default } => {
                let consts = cases
                    .iter()
                    .all(|c| matches!(dp.graph[c.1].op, Op::Const { .. }));
                let k = cases.len() as u64 + default.is_some() as u64;
                if consts {
                    // each output bit is an OR of the taps whose constant has that bit set
                    let taps: u64 = cases.iter().map(|c| c.0.len() as u64).sum();
                    r.lut += w * taps.div_ceil(6).max(1);
                } else if k > 1 {
                    // AND-OR: three (select, data) pairs per LUT6, then an OR tree
                    let taps: u64 = cases.iter().map(|c| c.0.len() as u64).sum::<u64>().max(k);
                    r.lut += w
                        * (k.div_ceil(3)
                            + k.div_ceil(3).saturating_sub(1).div_ceil(5)
                            + taps.div_ceil(12));
                } else {
                    r.lut += w;
                }
            }
            Op::Rom {
                data, style, group, ..
            } => {
                // the two read ports of one block RAM count once (the second port is free)
                let second_port = group.is_some_and(|g| !seen_groups.insert(g));
                match style {
                    RomStyle::Block if second_port => {}
                    RomStyle::Block => r.bram18 += bram18_for(data.len(), node.width),
                    RomStyle::Distributed => r.lut += rom_luts(data.len(), node.width),
                }
                r.ff += if *style == RomStyle::Block { 0 } else { w };
            }
            Op::Reg { src, .. } => {
                if !matches!(dp.graph[*src].op, Op::Const { .. }) {
                    r.ff += w;
                }
            }
        }
    }
    // valid pipe, in_ready and out_valid
    let top = &mut per[nl];
    top.ff += dp.max_tap() as u64 + 1;
    top.lut += dp.ii.saturating_sub(1).div_ceil(6) as u64 + 1;
    let mut total = Resources::default();
    for r in &per {
        total.add(r);
    }
    (total, per)
}

/// Percent of the device.
pub fn utilization(r: &Resources, dev: &Device) -> Resources {
    let p = |v: u64, cap: u64| if cap == 0 { 0 } else { (v * 100).div_ceil(cap) };
    Resources {
        lut: p(r.lut, dev.lut),
        ff: p(r.ff, dev.ff),
        dsp: p(r.dsp, dev.dsp),
        bram18: p(r.bram18, dev.bram18()),
        lutram: p(r.lutram, dev.lutram),
    }
}

pub fn pct(v: u64, cap: u64) -> f64 {
    if cap == 0 {
        0.0
    } else {
        v as f64 * 100.0 / cap as f64
    }
}
