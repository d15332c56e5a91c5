//! Budgeted scheduling and binding: per layer, the binding (LUT shift-add or DSP MAC with a reuse
//! factor; ROM lanes in block or distributed RAM) that minimises latency (or area under a latency
//! bound) while the whole design fits the budget.

use crate::error::{Error, ErrorKind, Result};
use crate::estimate::{Resources, estimate, estimate_with_facts, pct};
use crate::hw::Datapath;
use crate::hw::build::{Entry, LayerChoice, Plan, build, build_part};
use crate::model::{ActFunc, LayerKind, Network};
use crate::target::Device;
use std::sync::Mutex;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective {
    Latency,
    Area,
}

/// Resource limits in absolute counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    pub lut: u64,
    pub ff: u64,
    pub dsp: u64,
    pub bram18: u64,
}

impl Budget {
    /// By default the core may take half the LUTs and flip-flops, a fifth of the DSP slices and
    /// a tenth of the block RAM: the rest stays for the system around it (DMA, AXI, PS logic).
    pub fn default_for(dev: &Device) -> Budget {
        Budget {
            lut: dev.lut / 2,
            ff: dev.ff / 2,
            dsp: dev.dsp / 5,
            bram18: dev.bram18() / 10,
        }
    }
    /// Parses `lut=70%,dsp=100%,bram=100%,ff=100%` (percent of the device or absolute counts;
    /// `bram` counts BRAM18 when absolute). Keys not given keep the defaults.
    pub fn parse(text: Option<&str>, dev: &Device) -> Result<Budget> {
        let mut b = Budget::default_for(dev);
        let Some(text) = text else { return Ok(b) };
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let bad = || {
                Error::new(
                    ErrorKind::Usage,
                    format!(
                        "--budget: `{part}` is not KEY=VALUE with KEY one of lut, ff, dsp, bram and VALUE a count or a percentage (e.g. lut=70%)"
                    ),
                )
            };
            let (k, v) = part.split_once('=').ok_or_else(bad)?;
            let cap = match k.trim().to_ascii_lowercase().as_str() {
                "lut" => dev.lut,
                "ff" => dev.ff,
                "dsp" => dev.dsp,
                "bram" | "bram18" => dev.bram18(),
                _ => return Err(bad()),
            };
            let v = v.trim();
            let val = if let Some(p) = v.strip_suffix('%') {
                let p: f64 = p.trim().parse().map_err(|_| bad())?;
                if !(0.0..=100.0).contains(&p) {
                    return Err(Error::new(
                        ErrorKind::Usage,
                        format!("--budget: {part}: a percentage is between 0% and 100%"),
                    ));
                }
                (cap as f64 * p / 100.0).floor() as u64
            } else {
                v.parse::<u64>().map_err(|_| bad())?
            };
            match k.trim().to_ascii_lowercase().as_str() {
                "lut" => b.lut = val,
                "ff" => b.ff = val,
                "dsp" => b.dsp = val,
                _ => b.bram18 = val,
            }
        }
        Ok(b)
    }
    fn fits(&self, r: &Resources) -> bool {
        r.lut <= self.lut && r.ff <= self.ff && r.dsp <= self.dsp && r.bram18 <= self.bram18
    }
}

#[derive(Debug, Clone)]
pub struct Options {
    pub clock_mhz: f64,
    pub objective: Objective,
    pub budget: Budget,
    /// Upper bound on latency for the area objective (ns).
    pub max_latency_ns: Option<f64>,
    /// Price DSP chains at every DSP count at once instead of a coarse grid refined around
    /// the chosen count (`coarse_counts`): slower, for checking that both choose alike. (The
    /// area objective always prices every count: the smallest design is seldom a chain the
    /// coarse grid's choice leads to.)
    pub every_dsp_count: bool,
}

impl Options {
    /// Whether DSP chains are priced on the coarse grid of DSP counts (refined around the
    /// chosen count) and chains that cannot beat the fastest plan without them are left out:
    /// the latency objective, unless `every_dsp_count`.
    fn coarse(&self) -> bool {
        !self.every_dsp_count && self.objective == Objective::Latency
    }
}

/// What the search picked for one layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pick {
    /// Option i of the layer's candidates (which may span more layers).
    Option(usize),
    /// Built by the DSP chain of an earlier layer.
    Chained,
}

/// One evaluated option for one layer.
#[derive(Debug, Clone)]
struct Cand {
    choice: LayerChoice,
    /// layers the choice builds (2·n − 1 for a DSP chain of n dense layers)
    span: usize,
    res: Resources,
    latency: u32,
    reuse: u32,
    desc: String,
    /// The top level's resources in its build (the input capture, for an option of the first
    /// layer; the valid pipe not counted).
    top: Resources,
    /// What its layers hand on to the next.
    exit: Entry,
}

pub struct Scheduled {
    pub dp: Datapath,
    pub plan: Plan,
    /// Why each layer got its binding.
    pub reasons: Vec<String>,
    /// What the clock rules out (`clock_notes`).
    pub clock_notes: Vec<String>,
}

/// What the option of layer `k` is, in the figures of the datapath it was built into (the DSPs,
/// lanes and ports that got work, which the report's table shows), not those it asked for.
fn describe(c: &LayerChoice, dp: &Datapath, k: usize) -> String {
    let lp = &dp.layers[k];
    let reuse = lp.reuse;
    match c {
        LayerChoice::Lut { ternary: false } => "LUT shift-add".into(),
        LayerChoice::Lut { ternary: true } => "LUT shift-add, ternary adders".into(),
        LayerChoice::Dsp { ring: false, .. } => format!("{} DSP MAC(s), R={reuse}", lp.parallel),
        LayerChoice::Dsp { ring: true, .. } => format!(
            "{} DSP MAC(s), inputs on a ring (zero weights too), R={reuse}",
            lp.parallel
        ),
        LayerChoice::Act { .. } if lp.kind == "argmax" => format!(
            "comparison tree, {} comparison(s) in {} level(s)",
            lp.parallel, lp.latency
        ),
        LayerChoice::Act { .. }
            if lp.binding == crate::hw::Binding::Logic && lp.kind != "softmax" =>
        {
            format!("{} lane(s) of element-wise logic", lp.parallel)
        }
        LayerChoice::Act { block, lanes } if lp.kind == "softmax" => format!(
            "exp and inverse tables in {} ROM, {} products {}, a pipeline of {} cycles",
            if *block { "block" } else { "distributed" },
            lp.parallel,
            if *lanes > 0 {
                "on DSP slices"
            } else {
                "in logic"
            },
            lp.latency
        ),
        LayerChoice::Act { block, .. } => format!(
            "{} lane(s), {} ROM, R={reuse}",
            lp.parallel,
            if *block { "block" } else { "distributed" }
        ),
        LayerChoice::Chain {
            dense,
            block,
            ring,
            wbram,
            ..
        } => {
            let rings = match (*ring, *wbram) {
                (true, true) => ", inputs from rotating rings, weights in block ROMs",
                (true, false) => ", inputs from rotating rings",
                (false, true) => ", weights in block ROMs",
                _ => "",
            };
            // the activations between: logic, or table ROMs with their read ports
            let acts: Vec<&crate::hw::LayerPlan> =
                (0..dense - 1).map(|i| &dp.layers[k + 2 * i + 1]).collect();
            let logic = |a: &&crate::hw::LayerPlan| a.binding == crate::hw::Binding::Logic;
            let kind = if *block { "block" } else { "distributed" };
            if *dense == 2 {
                if logic(&acts[0]) {
                    format!(
                        "{} DSP MAC(s) shared by this layer and the dense layer after the next, the activation between as logic, overlapped{rings}; R={reuse}",
                        lp.parallel
                    )
                } else {
                    format!(
                        "{} DSP MAC(s) shared by this layer and the dense layer after the next, the activation between through {} {kind} ROM port(s), overlapped{rings}; R={reuse}",
                        lp.parallel, acts[0].parallel
                    )
                }
            } else {
                let how = if acts.iter().all(logic) {
                    "as logic".to_string()
                } else {
                    let ports: Vec<String> = acts
                        .iter()
                        .map(|a| {
                            if logic(a) {
                                "logic".to_string()
                            } else {
                                a.parallel.to_string()
                            }
                        })
                        .collect();
                    format!("through {kind} ROM port(s) ({})", ports.join(", "))
                };
                format!(
                    "{} DSP MAC(s) shared by this layer and the next {} dense layers, the activations between {how}, overlapped{rings}; R={reuse}",
                    lp.parallel,
                    dense - 1
                )
            }
        }
        LayerChoice::Chained => CHAINED.into(),
    }
}

const CHAINED: &str = "on the DSP chain of an earlier layer";

/// The resources and latency of the layers `k..k + span` of a built datapath (`per`: its
/// per-layer estimate).
fn span_figures(dp: &Datapath, per: &[Resources], k: usize, span: usize) -> (Resources, u32) {
    let mut res = Resources::default();
    for r in &per[k..k + span] {
        res.add(r);
    }
    let (first, last) = (&dp.layers[k], &dp.layers[k + span - 1]);
    (res, last.start_cycle + last.latency - first.start_cycle)
}

fn choices(
    net: &Network,
    k: usize,
    dev: &Device,
    period: f64,
    budget: &Budget,
) -> Vec<LayerChoice> {
    let l = &net.layers[k];
    let mut v = Vec::new();
    match &l.kind {
        LayerKind::Dense(d) => {
            // shift-add trees: every adder is at least as wide as the input, and an adder tree
            // has one adder fewer than it has terms; skip the option when even that cannot fit
            let terms: usize =
                d.w.iter()
                    .flatten()
                    .filter(|w| **w != 0)
                    .map(|&w| crate::hw::csd::csd(w).len())
                    .sum();
            // (shared subexpressions and ternary adders take the paper models' matrices to
            // about a third of this, so the option is kept while a quarter of it fits)
            let lower = terms.saturating_sub(d.units()) as u64 * l.in_fmt.bits as u64 / 4;
            if lower <= budget.lut {
                v.push(LayerChoice::Lut { ternary: false });
                if dev.ternary {
                    v.push(LayerChoice::Lut { ternary: true });
                }
            }
            let working = (0..d.units())
                .filter(|&j| d.w.iter().any(|r| r[j] != 0))
                .count();
            if working > 0 && dsp_ok(net, k, dev, period) {
                // up to four DSPs per unit (a unit's partial sums are added at the end), at
                // most one per product and no more than the device has
                let nz = d.w.iter().flatten().filter(|w| **w != 0).count();
                let most = (4 * working).min(nz).min(dev.dsp as usize).max(1);
                let counts = dsp_counts(most, budget, products_take_dsps(net, k));
                for &p in &counts {
                    v.push(LayerChoice::Dsp {
                        dsps: p,
                        ring: false,
                    });
                }
                // a sparse matrix's inputs on a ring (zero weights take phases, but no DSP needs
                // a multiplexer over the inputs: what lets many DSPs fit a LUT budget); a
                // nearly dense one (90%) is on a ring anyway
                let n_in = d.w.len();
                if n_in >= 8 && nz * 10 < 9 * working * n_in {
                    for &p in counts.iter().filter(|&&p| p >= 3) {
                        v.push(LayerChoice::Dsp {
                            dsps: p,
                            ring: true,
                        });
                    }
                }
            }
        }
        LayerKind::Act(a) => {
            let (rom, big) = (table_act(a), bram_pays(a));
            if !rom {
                v.push(LayerChoice::Act {
                    lanes: l.n_in,
                    block: false,
                });
            } else {
                let mut lanes = l.n_in;
                loop {
                    v.push(LayerChoice::Act {
                        lanes,
                        block: false,
                    });
                    if big && dev.t_bram + dev.t_reg + 2.0 * dev.t_lut <= dev.usable(period) {
                        v.push(LayerChoice::Act { lanes, block: true });
                    }
                    if lanes == 1 {
                        break;
                    }
                    lanes = lanes.div_ceil(2);
                }
            }
        }
        // the comparison tree
        LayerKind::ArgMax => v.push(LayerChoice::Act {
            lanes: 1,
            block: false,
        }),
        // its two tables in LUTs or, when they are worth it and a block RAM read fits a
        // cycle, in block RAM
        // and its products on DSP slices (`lanes` 1) or in logic (`lanes` 0)
        LayerKind::Softmax(sm) => {
            let bits = (sm.exp_a.len() as u64 * sm.acc.bits as u64)
                .max(sm.inv.len() as u64 * sm.inv_fmt.bits as u64);
            let bram =
                bits >= 2048 && dev.t_bram + dev.t_reg + 2.0 * dev.t_lut <= dev.usable(period);
            for lanes in [1, 0] {
                v.push(LayerChoice::Act {
                    lanes,
                    block: false,
                });
                if bram {
                    v.push(LayerChoice::Act { lanes, block: true });
                }
            }
        }
    }
    v
}

/// The DSP counts an option is priced at, from `most` down: every count up to 32 and steps of
/// about 10% above (fine enough to use a DSP budget well). When every product takes a DSP slice
/// (`capped`), none above the budget (those never fit) but `most`, the fastest option, which the
/// report names.
fn dsp_counts(most: usize, budget: &Budget, capped: bool) -> Vec<usize> {
    let mut counts = Vec::new();
    let mut p = most;
    while p > 32 {
        counts.push(p);
        p = ((p as f64 / 1.1).floor() as usize).min(p - 1);
    }
    counts.extend((1..=most.min(32)).rev());
    if capped {
        counts.retain(|&p| p as u64 <= budget.dsp || p == most);
    }
    counts
}

/// Which DSP counts of a chain are priced (see `coarse_counts`).
#[derive(Clone, Copy)]
enum Grid {
    All,
    Coarse,
    /// The counts between the coarse neighbours of this one.
    Around(usize),
}

/// The DSP counts a DSP chain is first priced at, out of `counts` (descending): 1 to 4, then
/// steps of at least 30%, the largest count within the budget and the largest of all. A chain
/// builds several layers for every count, so pricing every count would cost most of a compile;
/// the counts around the one a plan chooses are priced afterwards (`Candidates::refine`), and
/// latency falls steadily with the count, so the fastest plan is the one every count would
/// give (`tests/pricing.rs` checks it). The area objective prices every count.
fn coarse_counts(counts: &[usize], budget: &Budget) -> Vec<usize> {
    let mut up: Vec<usize> = counts.to_vec();
    up.sort_unstable();
    up.dedup();
    let edge = up.iter().copied().filter(|&p| p as u64 <= budget.dsp).max();
    let top = up.last().copied();
    let mut kept: Vec<usize> = Vec::new();
    for &p in &up {
        let step = kept
            .last()
            .is_none_or(|&q| p <= 4 || p as f64 >= q as f64 * 1.3);
        if step || Some(p) == edge || Some(p) == top {
            kept.push(p);
        }
    }
    kept.reverse();
    kept
}

/// Whether activation `a` is read from a table ROM (else it is logic).
fn table_act(a: &crate::model::Activation) -> bool {
    matches!(a.func, ActFunc::Table(_) | ActFunc::Exact(_))
}

/// Whether activation `a`'s table is worth block RAM: tables of at least 2 Kbit.
fn bram_pays(a: &crate::model::Activation) -> bool {
    match &a.func {
        ActFunc::Table(t) => t.size as u64 * a.out.bits as u64 >= 2048,
        _ => true,
    }
}

/// Whether every time-shared product of dense layer k surely takes a DSP slice
/// (`rules::product_in_luts` is false for it: a non-zero weight keeps the product at least as
/// wide as the input, and a weight of 2 significant bits makes the weight port that wide).
fn products_take_dsps(net: &Network, k: usize) -> bool {
    let l = &net.layers[k];
    let LayerKind::Dense(d) = &l.kind else {
        return false;
    };
    let w_bits = if d.w.iter().flatten().any(|&w| w >= 1 || w <= -2) {
        2
    } else {
        1
    };
    !crate::hw::rules::product_in_luts(l.in_fmt.bits, w_bits, l.in_fmt.bits)
}

/// Whether dense layer k's products fit a DSP slice at this clock.
fn dsp_ok(net: &Network, k: usize, dev: &Device, period: f64) -> bool {
    let l = &net.layers[k];
    let LayerKind::Dense(d) = &l.kind else {
        return false;
    };
    let fits = l.in_fmt.bits + (!l.in_fmt.signed) as u32 <= dev.dsp_a && d.w_fmt.bits <= dev.dsp_b
        || l.in_fmt.bits + (!l.in_fmt.signed) as u32 <= dev.dsp_b && d.w_fmt.bits <= dev.dsp_a;
    fits && dev.t_dsp + dev.t_reg + dev.t_lut <= period
}

/// What the clock rules out, for the report: a DSP48E1 multiply-accumulate that does not fit a
/// cycle (no layer then uses DSPs), a block-RAM read without its output register whose logic after
/// it does not fit (tables are then LUT ROMs). Said only where the model has such layers.
fn clock_notes(net: &Network, dev: &Device, clock_mhz: f64) -> Vec<String> {
    let period = 1000.0 / clock_mhz;
    let mut v = Vec::new();
    let dense = net
        .layers
        .iter()
        .any(|l| matches!(l.kind, LayerKind::Dense(_)));
    if dense && dev.t_dsp + dev.t_reg + dev.t_lut > period {
        v.push(format!(
            "at {clock_mhz} MHz ({period:.3} ns) a DSP48E1 multiply-accumulate ({:.2} ns, with its register and a LUT level) does not fit a cycle: every product is LUT logic",
            dev.t_dsp + dev.t_reg + dev.t_lut
        ));
    }
    let tables = net
        .layers
        .iter()
        .any(|l| matches!(&l.kind, LayerKind::Act(a) if bram_pays(a)));
    if tables && dev.t_bram + dev.t_reg + 2.0 * dev.t_lut > dev.usable(period) {
        v.push(format!(
            "at {clock_mhz} MHz a block-RAM read without its output register ({:.2} ns to data) and two LUT levels do not fit the {:.2} ns a cycle leaves with the margin: tables are LUT ROMs",
            dev.t_bram,
            dev.usable(period)
        ));
    }
    v
}

/// `clock_notes` as the end of an error message.
fn clock_suffix(net: &Network, dev: &Device, clock_mhz: f64) -> String {
    clock_notes(net, dev, clock_mhz)
        .iter()
        .map(|n| format!("; {n}"))
        .collect()
}

/// The DSP-chain options of the `dense` dense layers from layer k (layers k .. k + 2·dense − 1):
/// DSP counts (`dsp_counts`) and, when an activation between is a table, read ports (powers of
/// two, block RAM or LUT ROM); a logic activation has every element's own logic.
fn chain_choices(
    net: &Network,
    k: usize,
    dense: usize,
    dev: &Device,
    period: f64,
    budget: &Budget,
    grid: Grid,
) -> Vec<LayerChoice> {
    let nz = |l: &crate::model::Layer| match &l.kind {
        LayerKind::Dense(d) => d.w.iter().flatten().filter(|w| **w != 0).count(),
        _ => 0,
    };
    let denses: Vec<usize> = (0..dense).map(|i| k + 2 * i).collect();
    let total: usize = denses.iter().map(|&d| nz(&net.layers[d])).sum();
    // the table activations between (a logic one, relu, ...: each element its own logic, as
    // soon as it is ready)
    let tables: Vec<&crate::model::Layer> = (0..dense - 1)
        .map(|i| &net.layers[k + 2 * i + 1])
        .filter(|l| matches!(&l.kind, LayerKind::Act(a) if table_act(a)))
        .collect();
    let logic = tables.is_empty();
    let big = !logic
        && tables
            .iter()
            .all(|l| matches!(&l.kind, LayerKind::Act(a) if bram_pays(a)));
    let widest = tables.iter().map(|l| l.n_in).max().unwrap_or(0).max(1);
    let bram_ok = big && dev.t_bram + dev.t_reg + 2.0 * dev.t_lut <= dev.usable(period);
    let most = total.min(dev.dsp as usize).max(1);
    let all = dsp_counts(
        most,
        budget,
        denses.iter().all(|&d| products_take_dsps(net, d)),
    );
    let coarse = coarse_counts(&all, budget);
    let counts: Vec<usize> = match grid {
        Grid::All => all,
        Grid::Coarse => coarse,
        Grid::Around(d) => {
            // the counts between the coarse neighbours of d (d's own are priced)
            let lo = coarse.iter().copied().filter(|&p| p < d).max().unwrap_or(0);
            let hi = coarse
                .iter()
                .copied()
                .filter(|&p| p > d)
                .min()
                .unwrap_or(usize::MAX);
            all.into_iter()
                .filter(|&p| p > lo && p < hi && !coarse.contains(&p))
                .collect()
        }
    };
    // the layers overlap, so a few ports keep up with the results (up to 16; LUT ROM ports
    // cost a table each: at most two)
    let mut v = Vec::new();
    for &dsps in &counts {
        if logic {
            v.push(LayerChoice::Chain {
                dsps,
                ports: net.layers[k + 1].n_in.max(1),
                block: false,
                dense,
                ring: false,
                wbram: false,
            });
            continue;
        }
        for ports in [1usize, 2, 4, 8, 16] {
            // (more ports than DSPs, or than an activation has elements, have nothing to do:
            // each DSP finishes at most one result a cycle)
            if ports > widest || ports > dsps {
                break;
            }
            if ports <= 2 {
                v.push(LayerChoice::Chain {
                    dsps,
                    ports,
                    block: false,
                    dense,
                    ring: false,
                    wbram: false,
                });
            }
            if bram_ok {
                v.push(LayerChoice::Chain {
                    dsps,
                    ports,
                    block: true,
                    dense,
                    ring: false,
                    wbram: false,
                });
            }
        }
    }
    // an option again with each DSP's weights (and select codes) in a block ROM, where its
    // programme is long enough for a LUT ROM to cost more than a block RAM (the device has a
    // block RAM a DSP, and the read and a register fit a cycle); priced whatever the budget's
    // block RAMs, so that the options do not depend on them
    let bram_fits = dev.t_bram + dev.t_reg <= dev.usable(period);
    let in_bram = |c: &LayerChoice| match *c {
        LayerChoice::Chain {
            dsps,
            ports,
            block,
            dense,
            ring,
            wbram: false,
        } if bram_fits && total.div_ceil(dsps) >= WBRAM_PHASES && dev.bram18() >= dsps as u64 => {
            Some(LayerChoice::Chain {
                dsps,
                ports,
                block,
                dense,
                ring,
                wbram: true,
            })
        }
        _ => None,
    };
    // each option again with the layers' inputs on rings, where a DSP's multiplexer over all
    // of a layer's inputs would be wide
    let wide = denses.iter().any(|&d| net.layers[d].n_in >= RING_INPUTS);
    if wide {
        let rings: Vec<LayerChoice> = v
            .iter()
            .filter_map(|c| match *c {
                // (up to two table ports, or logic: more ports than two seldom pay with the
                // few products a ring DSP finishes at a time, and each option is a build)
                LayerChoice::Chain {
                    dsps,
                    ports,
                    block,
                    dense,
                    ..
                } if dsps >= 2 && (logic || ports <= 2) => Some(LayerChoice::Chain {
                    dsps,
                    ports,
                    block,
                    dense,
                    ring: true,
                    wbram: false,
                }),
                _ => None,
            })
            .collect();
        // and with each DSP's weights and select codes in block ROMs
        let wb: Vec<LayerChoice> = rings.iter().filter_map(in_bram).collect();
        v.extend(rings);
        v.extend(wb);
    }
    // a chain without rings gets its weights in block ROMs where it has no ring options (one
    // DSP, or narrow layers)
    let plain: Vec<LayerChoice> = v
        .iter()
        .filter(|c| matches!(c, LayerChoice::Chain { dsps, ring: false, .. } if *dsps < 2 || !wide))
        .filter_map(in_bram)
        .collect();
    v.extend(plain);
    v
}

/// Phases per DSP (products ÷ DSPs) from which a DSP chain is also priced with its weights in
/// block ROMs: a LUT ROM of that depth takes a LUT6 per 64 entries and bit, a block RAM holds
/// 2 048 entries of 9 bits.
const WBRAM_PHASES: usize = 256;

/// Inputs of a dense layer from which a DSP chain is also priced with its inputs on rings.
const RING_INPUTS: usize = 16;

fn base_plan(net: &Network) -> Plan {
    Plan {
        layers: net
            .layers
            .iter()
            .map(|l| match &l.kind {
                LayerKind::Dense(_) => LayerChoice::Lut { ternary: false },
                LayerKind::Act(_) => LayerChoice::Act {
                    lanes: l.n_in,
                    block: false,
                },
                LayerKind::ArgMax | LayerKind::Softmax(_) => LayerChoice::Act {
                    lanes: 1,
                    block: false,
                },
            })
            .collect(),
    }
}

/// What the estimate says of a plan as built.
#[derive(Debug, Clone)]
pub struct Figures {
    pub total: Resources,
    pub per: Vec<Resources>,
    pub latency: u32,
    pub ii: u32,
}

/// Every layer's evaluated options (for one clock), to choose plans from under many budgets.
pub struct Candidates {
    /// The figures of the plans built so far (by plan and clock): many budgets choose the same.
    built: Mutex<std::collections::HashMap<(Plan, u64), Figures>>,
    cands: Vec<Vec<Cand>>,
    /// What each layer's options were priced from (None: the network's inputs).
    entries: Vec<Option<Entry>>,
    top: Resources,
    base: Plan,
}

impl Candidates {
    /// The figures of `plan` as built (from the memo when it was built before).
    fn figures(&self, net: &Network, dev: &Device, clock_mhz: f64, plan: &Plan) -> Result<Figures> {
        let key = (plan.clone(), clock_mhz.to_bits());
        let memo = || self.built.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(f) = memo().get(&key) {
            return Ok(f.clone());
        }
        let dp = build(net, plan, dev, clock_mhz)?;
        let (total, per) = estimate(&dp, dev);
        let f = Figures {
            total,
            per,
            latency: dp.latency,
            ii: dp.ii,
        };
        memo().insert(key, f.clone());
        Ok(f)
    }

    /// The options of layer `k` as priced: the choice, the layers it builds, its resources and
    /// cycles.
    pub fn priced(&self, k: usize) -> Vec<(LayerChoice, usize, Resources, u32)> {
        self.cands
            .get(k)
            .map(|v| {
                v.iter()
                    .map(|c| (c.choice, c.span, c.res, c.latency))
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// How many times `schedule` prices layers again from a chosen plan.
const SETTLE_ROUNDS: usize = 5;

/// Chooses the plan and builds its datapath.
pub fn schedule(net: &Network, dev: &Device, opts: &Options) -> Result<Scheduled> {
    Ok(schedule_priced(net, dev, opts)?.1)
}

/// `schedule`, with the options as they were priced for the plan chosen.
pub fn schedule_priced(
    net: &Network,
    dev: &Device,
    opts: &Options,
) -> Result<(Candidates, Scheduled)> {
    check_lower_bound(net, dev, opts)?;
    let mut c = candidates(net, dev, opts)?;
    // price again from what the chosen plan's layers hand on, until the plan reads what its
    // options were priced from (a few rounds at most)
    // and price the DSP counts around the chains the plan chooses
    for _ in 0..SETTLE_ROUNDS {
        let s = choose(net, dev, opts, &c)?;
        if !c.refine(net, dev, opts, &s.plan)? && !c.settle(net, dev, opts, &s.plan)? {
            return Ok((c, s));
        }
    }
    let s = choose(net, dev, opts, &c)?;
    Ok((c, s))
}

/// The fewest LUTs dense layer `k` can take under `budget`: as shift-add logic, a quarter of one
/// adder bit per input bit for every CSD digit beyond a unit's first (shared subexpressions and
/// ternary adders bring the paper models' matrices to about a third of the unshared count); on
/// DSP MACs, its non-zero weights in LUT ROMs, 64 bits a LUT, counting only the weight bits that
/// are not the same in every weight. 0 for element-wise layers.
fn lut_lower_bound(net: &Network, k: usize, dev: &Device, period: f64, budget: &Budget) -> u64 {
    let l = &net.layers[k];
    let LayerKind::Dense(d) = &l.kind else {
        return 0;
    };
    let nz: Vec<i128> = d.w.iter().flatten().copied().filter(|w| *w != 0).collect();
    let terms: usize = nz.iter().map(|&w| crate::hw::csd::csd(w).len()).sum();
    let lut = terms.saturating_sub(d.units()) as u64 * l.in_fmt.bits as u64 / 4;
    if budget.dsp == 0 || !dsp_ok(net, k, dev, period) {
        return lut;
    }
    let bits = d.w_fmt.bits.min(127);
    let varying = (0..bits)
        .filter(|&b| {
            let first = (nz.first().copied().unwrap_or(0) >> b) & 1;
            nz.iter().any(|&w| (w >> b) & 1 != first)
        })
        .count() as u64;
    lut.min(nz.len() as u64 * varying / 64)
}

/// The most values a layer may read or produce in a design. Only a wide input through
/// element-wise layers comes near it (a dense layer's kernel holds every weight); building a
/// design of a million such values took minutes and more than 6 GB.
pub const MAX_LAYER_VALUES: usize = 65_536;

/// Refuses at once a model whose dense layers need more LUTs than the budget under any binding
/// (`lut_lower_bound`), naming the shortfall and the smallest device whose default budget
/// would hold it, before any candidate is built; and a layer wider than `MAX_LAYER_VALUES`.
pub fn check_lower_bound(net: &Network, dev: &Device, opts: &Options) -> Result<()> {
    if let Some(l) = net
        .layers
        .iter()
        .find(|l| l.n_in.max(l.n_out) > MAX_LAYER_VALUES)
    {
        return Err(Error::new(
            ErrorKind::Hardware,
            format!(
                "{}: layer {} (`{}`) is {} values wide; a design holds layers of at most {MAX_LAYER_VALUES} values",
                net.source,
                l.index,
                l.name,
                l.n_in.max(l.n_out)
            ),
        ));
    }
    let period = 1000.0 / opts.clock_mhz;
    let need = |d: &Device, b: &Budget| -> u64 {
        (0..net.layers.len())
            .map(|k| lut_lower_bound(net, k, d, period, b))
            .sum()
    };
    let least = need(dev, &opts.budget);
    if least <= opts.budget.lut {
        return Ok(());
    }
    let weights: usize = net
        .layers
        .iter()
        .map(|l| match &l.kind {
            LayerKind::Dense(d) => d.nonzero_weights(),
            _ => 0,
        })
        .sum();
    let mut devices: Vec<&Device> = crate::target::DEVICES.iter().collect();
    devices.sort_by_key(|d| d.lut);
    let fits = devices.iter().find(|d| {
        let b = Budget::default_for(d);
        need(d, &b) <= b.lut
    });
    Err(Error::new(
        ErrorKind::Hardware,
        format!(
            "{}: the model does not fit the budget: its {weights} non-zero weights need at least about {least} LUTs ({:.0}% of the {}), as weight ROMs of DSP MACs or as shift-add logic, and the budget has lut={}; {}",
            net.source,
            pct(least, dev.lut),
            dev.name,
            opts.budget.lut,
            match fits {
                Some(d) => format!(
                    "at its default budget it could fit the {} (`--target {}`, {} LUTs), or raise --budget lut",
                    d.part, d.name, d.lut
                ),
                None => "no device of `mlp2rtl targets` has that many: prune or quantize the network further".to_string(),
            }
        ) + &clock_suffix(net, dev, opts.clock_mhz),
    ))
}

/// Evaluates every option of every layer once (the LUT option only where `opts.budget` could
/// hold it). Each option is built alone (`build_part`): the layers it builds from the values
/// the layers before hand on, and no other layer, so pricing grows with the model's size, not
/// with its size times its options. A layer's options read what the first option of the layer
/// before hands on; `settle` prices them again from what a chosen plan hands on.
pub fn candidates(net: &Network, dev: &Device, opts: &Options) -> Result<Candidates> {
    let period = 1000.0 / opts.clock_mhz;
    let nl = net.layers.len();
    // every option of every layer, then the DSP chains (dense, activation, dense, ... on one
    // DSP pool)
    let mut jobs: Vec<Vec<Job>> = (0..nl).map(|_| Vec::new()).collect();
    for (k, js) in jobs.iter_mut().enumerate() {
        for choice in choices(net, k, dev, period, &opts.budget) {
            js.push(Job { k, choice, span: 1 });
        }
    }
    let grid = if opts.coarse() {
        Grid::Coarse
    } else {
        Grid::All
    };
    let mut chains: Vec<Vec<Job>> = (0..nl).map(|_| Vec::new()).collect();
    for (k, js) in chains.iter_mut().enumerate() {
        // chains of 2, 3, ... dense layers, as long as the layers after can join
        let mut dense = 2;
        while crate::hw::build::chainable_over(net, k, dense)
            && (0..dense).all(|i| dsp_ok(net, k + 2 * i, dev, period))
        {
            for choice in chain_choices(net, k, dense, dev, period, &opts.budget, grid) {
                js.push(Job {
                    k,
                    choice,
                    span: 2 * dense - 1,
                });
            }
            dense += 1;
        }
    }
    let total = jobs.iter().chain(&chains).map(Vec::len).sum::<usize>() as u64;
    let progress = Mutex::new(crate::progress::Progress::new("pricing", total));
    let mut c = Candidates {
        built: Default::default(),
        cands: vec![Vec::new(); nl],
        entries: vec![None; nl],
        top: Resources::default(),
        base: base_plan(net),
    };
    // layer by layer: a layer's options read what its first option hands on
    let mut entry: Option<Entry> = None;
    for (k, js) in jobs.iter().enumerate() {
        if js.is_empty() {
            // no binding of this layer fits the budget or the clock
            let lat_bound = opts.max_latency_ns.map(|ns| (ns / period).floor() as u32);
            return Err(no_fit(net, dev, opts, lat_bound, None));
        }
        c.price_layer(net, dev, opts.clock_mhz, js, entry, &progress)?;
        if k == 0 {
            c.top = c.cands[0]
                .iter()
                .find(|o| o.span == 1)
                .map_or(c.top, |o| o.top);
        }
        entry = c.cands[k]
            .iter()
            .find(|o| o.span == 1)
            .map(|o| o.exit.clone());
        if entry.is_none() {
            return Err(Error::new(
                ErrorKind::Hardware,
                format!("internal: {} has no binding", net.layers[k].label()),
            ));
        }
    }
    // the chains, from what their first layer's options were priced from; under the latency
    // objective not those that take longer than the fastest plan without chains
    if opts.coarse()
        && chains.iter().any(|v| !v.is_empty())
        && let Ok((pick, _, _)) = choose_picks(net, dev, opts, &c, true)
    {
        let fastest = 1 + pick
            .iter()
            .enumerate()
            .filter_map(|(k, p)| match *p {
                Pick::Option(i) => Some(c.cands[k][i].latency),
                Pick::Chained => None,
            })
            .sum::<u32>();
        let needed = crate::hw::build::needed_values(net);
        for js in &mut chains {
            // (the input capture register takes the first cycle)
            js.retain(|j| chain_cycles_at_least(net, &needed, j) < fastest);
        }
        let left = jobs.iter().chain(&chains).map(Vec::len).sum::<usize>() as u64;
        progress
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .set_total(left);
    }
    for (k, js) in chains.iter().enumerate() {
        c.add_priced(net, dev, opts.clock_mhz, k, js, &progress)?;
    }
    Ok(c)
}

/// The fewest cycles the layers of chain job `j` can take: each of its DSP MACs does a product
/// a cycle, and the units nobody reads (`needed`, from `needed_values`) have none
/// (`tests/pricing.rs` checks every priced chain against it).
fn chain_cycles_at_least(net: &Network, needed: &[Vec<bool>], j: &Job) -> u32 {
    let LayerChoice::Chain { dsps, .. } = j.choice else {
        return 0;
    };
    let products: usize = (j.k..j.k + j.span)
        .map(|k| match &net.layers[k].kind {
            LayerKind::Dense(d) => (0..d.units())
                .filter(|&u| needed[k + 1].get(u).copied().unwrap_or(true))
                .map(|u| d.w.iter().filter(|r| r[u] != 0).count())
                .sum(),
            LayerKind::Act(_) | LayerKind::ArgMax | LayerKind::Softmax(_) => 0,
        })
        .sum();
    products.div_ceil(dsps.max(1)) as u32
}

impl Candidates {
    /// Prices `jobs` (the options of one layer) from `entry` and keeps them as the layer's.
    fn price_layer(
        &mut self,
        net: &Network,
        dev: &Device,
        clock_mhz: f64,
        jobs: &[Job],
        entry: Option<Entry>,
        progress: &Mutex<crate::progress::Progress>,
    ) -> Result<()> {
        let Some(k) = jobs.first().map(|j| j.k) else {
            return Ok(());
        };
        let priced = price_all(
            net,
            dev,
            clock_mhz,
            &self.base,
            jobs,
            entry.as_ref(),
            progress,
        );
        self.cands[k] = priced.into_iter().collect::<Result<Vec<Cand>>>()?;
        self.entries[k] = entry;
        Ok(())
    }

    /// Prices `jobs` (more options of layer k, e.g. DSP chains) from what the layer's options
    /// were priced from, and adds them to the layer's.
    fn add_priced(
        &mut self,
        net: &Network,
        dev: &Device,
        clock_mhz: f64,
        k: usize,
        jobs: &[Job],
        progress: &Mutex<crate::progress::Progress>,
    ) -> Result<()> {
        if jobs.is_empty() {
            return Ok(());
        }
        let entry = self.entries[k].as_ref();
        for r in price_all(net, dev, clock_mhz, &self.base, jobs, entry, progress) {
            self.cands[k].push(r?);
        }
        Ok(())
    }

    /// Prices the DSP counts around each DSP chain of `plan` (and each DSP layer of `plan` where
    /// a chain could start) that the first pricing skipped
    /// (`coarse_counts`), for chains of every length from its first layer, from the input the
    /// chain was priced from. Returns whether any option
    /// was added.
    pub fn refine(
        &mut self,
        net: &Network,
        dev: &Device,
        opts: &Options,
        plan: &Plan,
    ) -> Result<bool> {
        let period = 1000.0 / opts.clock_mhz;
        let mut added = false;
        if !opts.coarse() {
            return Ok(false);
        }
        for (k, c) in plan.layers.iter().enumerate() {
            // a chain of the plan, or a DSP layer of the plan where a chain could start (a
            // chain there at about its DSP count may be the faster one)
            let dsps = match *c {
                LayerChoice::Chain { dsps, .. } => dsps,
                LayerChoice::Dsp { dsps, .. } if crate::hw::build::chainable_over(net, k, 2) => {
                    dsps
                }
                _ => continue,
            };
            // around this count, the chains of every length from this layer (a longer or
            // shorter chain may be the faster one at a count the grid skipped)
            let mut jobs: Vec<Job> = Vec::new();
            let mut dense = 2;
            while crate::hw::build::chainable_over(net, k, dense)
                && (0..dense).all(|i| dsp_ok(net, k + 2 * i, dev, period))
            {
                jobs.extend(
                    chain_choices(net, k, dense, dev, period, &opts.budget, Grid::Around(dsps))
                        .into_iter()
                        .filter(|ch| !self.cands[k].iter().any(|o| o.choice == *ch))
                        .map(|choice| Job {
                            k,
                            choice,
                            span: 2 * dense - 1,
                        }),
                );
                dense += 1;
            }
            if jobs.is_empty() {
                continue;
            }
            let progress = Mutex::new(crate::progress::Progress::new("pricing", jobs.len() as u64));
            self.add_priced(net, dev, opts.clock_mhz, k, &jobs, &progress)?;
            added = true;
        }
        Ok(added)
    }

    /// Prices again, along `plan`, every layer whose input differs from what the plan's layers
    /// before it hand on (a DSP layer hands on its results over several cycles, a LUT layer
    /// all at once). Returns whether any layer was priced again.
    pub fn settle(
        &mut self,
        net: &Network,
        dev: &Device,
        opts: &Options,
        plan: &Plan,
    ) -> Result<bool> {
        let total = self.cands.iter().map(Vec::len).sum::<usize>() as u64;
        let progress = Mutex::new(crate::progress::Progress::new("pricing", total));
        let mut entry: Option<Entry> = None;
        let mut changed = false;
        let mut k = 0;
        while k < plan.layers.len() {
            if self.entries[k] != entry {
                let jobs: Vec<Job> = self.cands[k]
                    .iter()
                    .map(|o| Job {
                        k,
                        choice: o.choice,
                        span: o.span,
                    })
                    .collect();
                self.price_layer(net, dev, opts.clock_mhz, &jobs, entry, &progress)?;
                changed = true;
            }
            let Some(o) = self.cands[k].iter().find(|o| o.choice == plan.layers[k]) else {
                return Err(Error::new(
                    ErrorKind::Hardware,
                    format!(
                        "internal: {} has no option {:?}",
                        net.layers[k].label(),
                        plan.layers[k]
                    ),
                ));
            };
            entry = Some(o.exit.clone());
            k += o.span;
        }
        Ok(changed)
    }
}

/// One option to price: `choice` for layer `k`, building `span` layers.
struct Job {
    k: usize,
    choice: LayerChoice,
    span: usize,
}

/// Prices `jobs`, on as many threads as the machine has cores (each build is independent;
/// the results come back in the jobs' order, so the outcome does not depend on the threads).
fn price_all(
    net: &Network,
    dev: &Device,
    clock_mhz: f64,
    base: &Plan,
    jobs: &[Job],
    entry: Option<&Entry>,
    progress: &Mutex<crate::progress::Progress>,
) -> Vec<Result<Cand>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let results: Vec<Mutex<Option<Result<Cand>>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, jobs.len().max(1));
    let work = || {
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(job) = jobs.get(i) else { break };
            let r = price(net, dev, clock_mhz, base, job, entry);
            *results[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
            let what = if job.span > 1 { " (DSP chain)" } else { "" };
            progress
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .inc(&format!("{}{what}", net.layers[job.k].name));
        }
    };
    std::thread::scope(|s| {
        for _ in 1..threads {
            s.spawn(work);
        }
        work();
    });
    results
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every job is priced")
        })
        .collect()
}

/// Builds the layers of `job` alone, from `entry`, and returns the option's figures. A layer
/// after them that may read only some bits of their results (an activation, a dense layer with
/// an explicit accumulator) is built too, as in `base` and not counted: which bits it reads
/// decides what they must compute.
fn price(
    net: &Network,
    dev: &Device,
    clock_mhz: f64,
    base: &Plan,
    job: &Job,
    entry: Option<&Entry>,
) -> Result<Cand> {
    let (k, c) = (job.k, job.choice);
    let mut p = base.clone();
    p.layers[k] = c;
    for l in &mut p.layers[k + 1..k + job.span] {
        *l = LayerChoice::Chained;
    }
    let mut end = k + job.span;
    let reads_part = |l: &crate::model::Layer| match &l.kind {
        LayerKind::Act(_) | LayerKind::ArgMax | LayerKind::Softmax(_) => true,
        LayerKind::Dense(d) => !d.acc_auto,
    };
    if net.layers.get(end).is_some_and(reads_part) {
        end += 1;
    }
    let part = build_part(net, &p, dev, clock_mhz, k..end, entry)?;
    let dp = &part.dp;
    let (_, per, facts) = estimate_with_facts(dp, dev, &dp.layer_outputs[job.span - 1]);
    let (res, latency) = span_figures(dp, &per, k, job.span);
    let mut top = per[net.layers.len()];
    top.ff = top.ff.saturating_sub(dp.vp_len() as u64 + 1);
    // what the job's own layers hand on (not the activation after them)
    let mut exit = part.exits[job.span - 1].clone();
    for (v, f) in exit.elems.iter_mut().zip(facts) {
        if let Some(v) = v {
            v.facts = Some(f);
        }
    }
    Ok(Cand {
        choice: c,
        span: job.span,
        res,
        latency,
        reuse: dp.layers[k].reuse,
        desc: describe(&c, dp, k),
        top,
        exit,
    })
}

/// The best plan among `c` under `opts` (budget, objective, latency bound), with the figures
/// of its build (the build is not kept: `choose` builds the plan it returns).
pub fn choose_plan(
    net: &Network,
    dev: &Device,
    opts: &Options,
    c: &Candidates,
) -> Result<(Plan, Figures)> {
    choose_picks(net, dev, opts, c, false).map(|(_, p, f)| (p, f))
}

/// The best pick among `c` under `opts`, its plan and the figures of its build. A `probe` gives
/// up (with an error that says nothing) where a full choice would build the smallest designs or
/// search again under a budget reduced by what the build exceeds.
fn choose_picks(
    net: &Network,
    dev: &Device,
    opts: &Options,
    c: &Candidates,
    probe: bool,
) -> Result<(Vec<Pick>, Plan, Figures)> {
    let period = 1000.0 / opts.clock_mhz;
    let (cands, top) = (&c.cands, c.top);
    let nl = net.layers.len();
    // search: exhaustive with branch and bound
    let lat_bound = opts.max_latency_ns.map(|ns| (ns / period).floor() as u32);
    // The search adds up the layers' options as priced one at a time; the design as built can
    // come out a little larger (shared control, the II of the whole design). When its estimate
    // exceeds the budget, the search runs again with the budget reduced by the excess, so a
    // chosen design always fits the budget in the estimate.
    let mut search_budget = opts.budget;
    let mut attempt = 0;
    // picks whose build exceeded the budget: the first `REJECT_ROUNDS` retries search the same
    // budget without them (the next best pick often fits), later ones a reduced budget
    let mut rejected: Vec<Vec<Pick>> = Vec::new();
    let live = Live::of(cands);
    let r = loop {
        attempt += 1;
        let mut best: Option<(f64, Vec<Pick>)> = None;
        let mut pick = vec![Pick::Option(0); nl];
        let mut smallest: Vec<(f64, Resources, Vec<Pick>)> = Vec::new();
        search(
            cands,
            &live,
            0,
            &mut pick,
            top,
            1, // the input capture register: layer 0 starts at cycle 1
            &search_budget,
            opts.objective,
            lat_bound,
            &mut best,
            &mut smallest,
            &rejected,
        );
        // the smallest design in the figures of its build, as a compile of it reports them:
        // the priced sum can be off either way, so the few smallest priced picks are built, and
        // the smallest that fits is taken when no priced pick did, else the smallest is named
        let fallback = |smallest: Vec<(f64, Resources, Vec<Pick>)>| {
            let mut built = Vec::new();
            let mut priced = None;
            for (_, acc, pick) in smallest {
                priced.get_or_insert(acc);
                let plan = plan_of(cands, &pick);
                if let Ok(f) = c.figures(net, dev, opts.clock_mhz, &plan) {
                    built.push((area_score(&f.total), pick, plan, f));
                }
            }
            built.sort_by(|a, b| a.0.total_cmp(&b.0));
            let least = built.first().map(|b| b.3.total).or(priced);
            match built.into_iter().find(|b| opts.budget.fits(&b.3.total)) {
                Some((_, pick, plan, f)) => Ok((pick, plan, f)),
                None => Err(no_fit(net, dev, opts, lat_bound, least)),
            }
        };
        let gave_up = || Error::new(ErrorKind::Hardware, "no plan in the probe");
        let Some((_, sel)) = best else {
            if probe {
                return Err(gave_up());
            }
            break fallback(smallest)?;
        };
        let plan = plan_of(cands, &sel);
        let f = c.figures(net, dev, opts.clock_mhz, &plan)?;
        let total = f.total;
        if opts.budget.fits(&total) {
            break (sel, plan, f);
        }
        if probe {
            return Err(gave_up());
        }
        if attempt == MAX_BUDGET_ROUNDS {
            break fallback(smallest)?;
        }
        rejected.push(sel);
        if attempt <= REJECT_ROUNDS {
            continue;
        }
        let b = &mut search_budget;
        let o = &opts.budget;
        b.lut = b.lut.saturating_sub(total.lut.saturating_sub(o.lut));
        b.ff = b.ff.saturating_sub(total.ff.saturating_sub(o.ff));
        b.dsp = b.dsp.saturating_sub(total.dsp.saturating_sub(o.dsp));
        b.bram18 = b
            .bram18
            .saturating_sub(total.bram18.saturating_sub(o.bram18));
    };
    Ok(r)
}

/// The best plan among `c` under `opts` (budget, objective, latency bound), built.
pub fn choose(net: &Network, dev: &Device, opts: &Options, c: &Candidates) -> Result<Scheduled> {
    let (sel, plan, f) = choose_picks(net, dev, opts, c, false)?;
    let mut dp = build(net, &plan, dev, opts.clock_mhz)?;
    let per = f.per;
    let cands = &c.cands;
    // the chosen options are described in the figures of the design as built (the table's)
    let mut reasons = Vec::new();
    for (k, p) in sel.iter().enumerate() {
        let i = match *p {
            Pick::Chained => {
                reasons.push(format!("{}: {CHAINED}", net.layers[k].name));
                dp.layers[k].reason = CHAINED.to_string();
                continue;
            }
            Pick::Option(i) => i,
        };
        let c = &cands[k][i];
        // compared with the options that build as many layers (a DSP chain of n dense layers
        // builds 2·n − 1)
        let same: Vec<&Cand> = cands[k].iter().filter(|o| o.span == c.span).collect();
        let fastest = *same
            .iter()
            .min_by_key(|c| (c.latency, c.res.lut + c.res.ff))
            .unwrap();
        let cheapest = *same
            .iter()
            .min_by_key(|c| c.res.lut + 60 * c.res.dsp + 100 * c.res.bram18)
            .unwrap();
        let why = if same.len() == 1 {
            "the only binding for this layer".to_string()
        } else if std::ptr::eq(c, fastest) {
            format!(
                "fastest option ({} cycles) and it fits the budget",
                c.latency
            )
        } else if opts.objective == Objective::Area && std::ptr::eq(c, cheapest) {
            "smallest option".to_string()
        } else {
            format!(
                "the faster {} ({} cycles, {} LUT, {} DSP) does not fit the budget together with the other layers",
                fastest.desc, fastest.latency, fastest.res.lut, fastest.res.dsp
            )
        };
        let (res, latency) = span_figures(&dp, &per, k, c.span);
        let r = format!(
            "{}: {} — {} cycles, {} LUT, {} DSP, {} BRAM18: {}",
            net.layers[k].name,
            describe(&c.choice, &dp, k),
            latency,
            res.lut,
            res.dsp,
            res.bram18,
            why
        );
        dp.layers[k].reason = why.clone();
        reasons.push(r);
    }
    Ok(Scheduled {
        dp,
        plan,
        reasons,
        clock_notes: clock_notes(net, dev, opts.clock_mhz),
    })
}

/// The plan of a pick.
fn plan_of(cands: &[Vec<Cand>], pick: &[Pick]) -> Plan {
    Plan {
        layers: pick
            .iter()
            .enumerate()
            .map(|(k, p)| match *p {
                Pick::Chained => LayerChoice::Chained,
                Pick::Option(i) => cands[k][i].choice,
            })
            .collect(),
    }
}

/// How many of the smallest priced designs `choose` builds when no priced design fits as built.
const SMALLEST_BUILT: usize = 6;

/// How many times `choose` reduces the budget by what a built design exceeds it.
const MAX_BUDGET_ROUNDS: usize = 8;
/// Of those, the first rounds search the same budget without the picks that did not fit.
const REJECT_ROUNDS: usize = 1;

/// The error when no design fits: the budget, and the smallest design found (`smallest`).
fn no_fit(
    net: &Network,
    dev: &Device,
    opts: &Options,
    lat_bound: Option<u32>,
    smallest: Option<Resources>,
) -> Error {
    let Some(s) = smallest else {
        return Error::new(
            ErrorKind::Hardware,
            format!(
                "{}: no design of the options this budget allows meets the latency bound{}: raise --max-latency-ns or the budget (lut={}, ff={}, dsp={}, bram18={})",
                net.source,
                lat_bound
                    .map(|l| format!(" of {l} cycles ({} ns)", opts.max_latency_ns.unwrap_or(0.0)))
                    .unwrap_or_default(),
                opts.budget.lut,
                opts.budget.ff,
                opts.budget.dsp,
                opts.budget.bram18
            ),
        );
    };
    Error::new(
        ErrorKind::Hardware,
        format!(
            "{}: no design fits the budget (lut={}, ff={}, dsp={}, bram18={}){}. The smallest design found needs lut={} ({:.0}%), ff={} ({:.0}%), dsp={} ({:.0}%), bram18={} ({:.0}%): use at least --budget lut={},ff={},dsp={},bram={}",
            net.source,
            opts.budget.lut,
            opts.budget.ff,
            opts.budget.dsp,
            opts.budget.bram18,
            lat_bound
                .map(|l| format!(" within {l} cycles"))
                .unwrap_or_default(),
            s.lut,
            pct(s.lut, dev.lut),
            s.ff,
            pct(s.ff, dev.ff),
            s.dsp,
            pct(s.dsp, dev.dsp),
            s.bram18,
            pct(s.bram18, dev.bram18()),
            s.lut,
            s.ff,
            s.dsp,
            s.bram18
        ) + &clock_suffix(net, dev, opts.clock_mhz),
    )
}

/// The options of each layer the search needs: not those another option of the layer (as many
/// layers built) matches or beats in cycles, II and every resource, so it is never worse under
/// any budget or objective. Of options alike in all that counts, the first is kept (the one the
/// search would take).
fn undominated(cands: &[Vec<Cand>]) -> Vec<Vec<usize>> {
    let le = |a: &Cand, b: &Cand| {
        a.span == b.span
            && a.latency <= b.latency
            && a.reuse <= b.reuse
            && a.res.lut <= b.res.lut
            && a.res.ff <= b.res.ff
            && a.res.dsp <= b.res.dsp
            && a.res.bram18 <= b.res.bram18
    };
    let same = |a: &Cand, b: &Cand| {
        (a.latency, a.res.lut, a.res.ff, a.res.dsp, a.res.bram18)
            == (b.latency, b.res.lut, b.res.ff, b.res.dsp, b.res.bram18)
    };
    cands
        .iter()
        .map(|v| {
            (0..v.len())
                .filter(|&i| {
                    !v.iter()
                        .enumerate()
                        .any(|(j, o)| j != i && le(o, &v[i]) && (j < i || !same(o, &v[i])))
                })
                .collect()
        })
        .collect()
}

/// What the search looks at: each layer's undominated options, and the least cycles and area
/// score the layers from k on can add (`min_lat[k]`, `min_area[k]`; 0 past the last).
struct Live {
    idx: Vec<Vec<usize>>,
    min_lat: Vec<u32>,
    min_area: Vec<f64>,
}

impl Live {
    fn of(cands: &[Vec<Cand>]) -> Live {
        let idx = undominated(cands);
        let n = cands.len();
        let (mut min_lat, mut min_area) = (vec![0u32; n + 1], vec![0f64; n + 1]);
        for k in (0..n).rev() {
            let (mut l, mut a) = (u32::MAX, f64::INFINITY);
            for &i in &idx[k] {
                let o = &cands[k][i];
                let next = (k + o.span).min(n);
                l = l.min(o.latency.saturating_add(min_lat[next]));
                a = a.min(area_score(&o.res) + min_area[next]);
            }
            min_lat[k] = l;
            min_area[k] = a;
        }
        Live {
            idx,
            min_lat,
            min_area,
        }
    }
}

fn area_score(r: &Resources) -> f64 {
    r.lut as f64 + 0.5 * r.ff as f64 + 60.0 * r.dsp as f64 + 100.0 * r.bram18 as f64
}

#[allow(clippy::too_many_arguments)]
fn search(
    c: &[Vec<Cand>],
    live: &Live,
    k: usize,
    pick: &mut Vec<Pick>,
    acc: Resources,
    lat: u32,
    budget: &Budget,
    obj: Objective,
    lat_bound: Option<u32>,
    best: &mut Option<(f64, Vec<Pick>)>,
    smallest: &mut Vec<(f64, Resources, Vec<Pick>)>,
    rejected: &[Vec<Pick>],
) {
    if k == c.len() {
        // the valid pipe: about a flip-flop per cycle of latency
        let mut acc = acc;
        acc.ff += lat as u64;
        let a = area_score(&acc);
        let in_time = lat_bound.is_none_or(|b| lat <= b);
        // the smallest design that meets the latency bound (what `--objective area` would
        // pick with budget enough), for the error message
        if in_time && (smallest.len() < SMALLEST_BUILT || a < smallest[smallest.len() - 1].0) {
            let at = smallest.partition_point(|s| s.0 <= a);
            smallest.insert(at, (a, acc, pick.clone()));
            smallest.truncate(SMALLEST_BUILT);
        }
        if !budget.fits(&acc) || !in_time || rejected.contains(pick) {
            return;
        }
        let ii = pick
            .iter()
            .enumerate()
            .filter_map(|(i, p)| match *p {
                Pick::Option(j) => Some(c[i][j].reuse),
                Pick::Chained => None,
            })
            .max()
            .unwrap_or(1) as f64;
        let score = match obj {
            Objective::Latency => lat as f64 * 1e9 + ii * 1e6 + a,
            Objective::Area => a * 1e3 + lat as f64,
        };
        if best.as_ref().map(|b| score < b.0).unwrap_or(true) {
            *best = Some((score, pick.clone()));
        }
        return;
    }
    for &i in &live.idx[k] {
        let cand = &c[k][i];
        let mut r = acc;
        r.add(&cand.res);
        let next = k + cand.span;
        // the least the layers after can add
        let lat_lb = lat + cand.latency + live.min_lat[next];
        let area_lb = area_score(&r) + live.min_area[next];
        // prune: past the latency bound (latency only grows), over budget already (resources
        // only grow), or cannot beat the best latency
        if lat_bound.is_some_and(|b| lat_lb > b) {
            continue;
        }
        if !budget.fits(&r) {
            // still track the smallest design for the error message
            if smallest.len() == SMALLEST_BUILT && area_lb >= smallest[SMALLEST_BUILT - 1].0 {
                continue;
            }
        } else if let Some((s, _)) = best {
            let lb = match obj {
                Objective::Latency => lat_lb as f64 * 1e9,
                Objective::Area => area_lb * 1e3 + lat_lb as f64,
            };
            if lb > *s {
                continue;
            }
        }
        pick[k] = Pick::Option(i);
        for p in pick.iter_mut().take(k + cand.span).skip(k + 1) {
            *p = Pick::Chained;
        }
        search(
            c,
            live,
            next,
            pick,
            r,
            lat + cand.latency,
            budget,
            obj,
            lat_bound,
            best,
            smallest,
            rejected,
        );
    }
}
