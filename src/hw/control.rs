//! How the RTL makes the taps (see the timing model in `hw`): which taps exist as signals, which
//! as flip-flops of the valid pipe and which as the output of a counter, and which binary phase
//! words are counters instead of ORs of taps. The Verilog emitter builds this plan and the
//! estimator prices it; both call `Datapath::control`, so they cannot disagree.
//!
//! The one primitive besides a flip-flop is the *window counter* `(base, n)`: a register that
//! holds p in the cycle where tap base + p is high (1 ≤ p < n) and 0 otherwise. It loads 1 when
//! tap `base` is high, counts up to n − 1 and returns to 0. It is exact when at most one tap of
//! [base + 1, base + n) is high at a time, i.e. n − 1 ≤ II: vectors are at least II cycles apart
//! (in_ready is low for II − 1 cycles after an accept), so tap `base` of a vector is high at the
//! earliest in the cycle where the one before is at p = n − 1 = II, and the load wins.
//! Three things are window counters:
//! - a binary phase (`Op::Phase` with at least `PHASE_COUNTER_MIN` phases and n ≤ II, and the
//!   phase of every windowed mux, `Datapath::mux_window`): its value is the counter;
//! - a stretch of the valid pipe no node reads, at least `STRETCH_COUNTER_MIN` taps long:
//!   counters of at most II taps each pass the vector on, the tap at the end is `counter ==
//!   n − 1`;
//! - in_ready when II − 1 is more than `READY_OR_MAX` taps: the counter (0, II) is 0 exactly
//!   when none of the taps 1..II − 1 is high.

use super::{Datapath, Op};
use std::collections::BTreeSet;

/// Binary phases of at least this many phases are window counters (fewer: ORs of taps).
pub const PHASE_COUNTER_MIN: u32 = 8;
/// Stretches of unread taps at least this long are window counters (shorter: flip-flops).
pub const STRETCH_COUNTER_MIN: u32 = 16;
/// in_ready is the OR of the taps 1..II − 1 up to this many taps, else a window counter.
pub const READY_OR_MAX: u32 = 16;

/// Bits of a window counter over n phases (values 0..n − 1).
pub fn counter_bits(n: u32) -> u32 {
    (32 - n.saturating_sub(1).leading_zeros()).max(1)
}

/// How a tap the design reads is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TapSource {
    /// Tap 0: the accept itself.
    Accept,
    /// A flip-flop of the valid-pipe run that starts at tap `run` (`n_vp` for run 1).
    Ff { run: u32 },
    /// The end of a stretch: the window counter `(base, n)` at n − 1.
    Counter { base: u32, n: u32 },
}

#[derive(Debug, Clone, Default)]
pub struct Control {
    /// The valid pipe's runs of flip-flops `[lo, hi]` (tap t in a run is one flip-flop, fed by
    /// tap t − 1).
    pub runs: Vec<(u32, u32)>,
    /// The window counters of the stretches, in tap order; counter k ends at a tap the design
    /// reads or where the next one starts.
    pub stretches: Vec<(u32, u32)>,
    /// in_ready is `counter (0, II) == 0` (else the OR of taps 1..II − 1, or always when II = 1).
    pub ready_counter: bool,
    /// Every window counter the RTL builds: phases, windowed muxes, stretches, in_ready.
    pub counters: BTreeSet<(u32, u32)>,
    /// The window counters of the top level (stretches and in_ready) no node's phase shares.
    pub top_counters: BTreeSet<(u32, u32)>,
}

impl Control {
    /// How tap `t` is made (None: the design does not read it).
    pub fn source(&self, t: u32) -> Option<TapSource> {
        if t == 0 {
            return Some(TapSource::Accept);
        }
        if let Some(&(lo, _)) = self.runs.iter().find(|r| r.0 <= t && t <= r.1) {
            return Some(TapSource::Ff { run: lo });
        }
        self.stretches
            .iter()
            .find(|s| s.0 + s.1 - 1 == t)
            .map(|&(base, n)| TapSource::Counter { base, n })
    }
    /// Flip-flops of the valid pipe (its runs).
    pub fn pipe_ffs(&self) -> u32 {
        self.runs.iter().map(|r| r.1 - r.0 + 1).sum()
    }
    /// Flip-flops of the top-level control: the valid pipe and the top-level counters.
    pub fn top_ffs(&self) -> u32 {
        self.pipe_ffs()
            + self
                .top_counters
                .iter()
                .map(|w| counter_bits(w.1))
                .sum::<u32>()
    }
}

impl Datapath {
    /// Whether the binary phase `Op::Phase { base, n }` is a window counter.
    pub fn phase_counted(&self, n: u32) -> bool {
        n >= PHASE_COUNTER_MIN && n <= self.ii
    }

    /// The taps the design reads as signals once phases are counters: enables, one-hot
    /// selects, the first tap of each window counter, the tap before the output valid and (when
    /// in_ready is their OR) the taps 1..II − 1.
    pub fn read_taps(&self) -> Vec<u32> {
        // a bitmap of the taps (a set of thousands of taps per time-shared multiplexer)
        let mut r: Vec<bool> = Vec::new();
        let mut put = |t: u32| {
            let t = t as usize;
            if t >= r.len() {
                r.resize((t + 1).max(2 * r.len()), false);
            }
            r[t] = true;
        };
        for id in self.graph.node_indices() {
            match &self.graph[id].op {
                Op::Phase { base, n } => {
                    if self.phase_counted(*n) {
                        put(*base);
                    } else {
                        // phase 0 has no bits
                        (*base + 1..*base + *n).for_each(&mut put);
                    }
                }
                Op::Mux { cases, default } => match self.mux_window(id) {
                    Some(w) => put(w.0),
                    None => {
                        for (ts, _) in cases {
                            super::rules::select_taps(ts).0.iter().for_each(|&t| put(t));
                        }
                        if default.is_some() {
                            let all: Vec<u32> =
                                cases.iter().flat_map(|c| c.0.iter().copied()).collect();
                            let (t, early) = super::rules::select_taps(&all);
                            if early {
                                t.iter().for_each(|&t| put(t));
                            }
                        }
                    }
                },
                op @ (Op::Rom { .. } | Op::Reg { .. }) => {
                    if let Some((t, _)) = super::rules::enable_taps(op) {
                        t.iter().for_each(|&t| put(t))
                    }
                }
                _ => {}
            }
        }
        if self.latency >= 2 {
            put(self.latency - 1);
        }
        if self.ii >= 2 && self.ii - 1 <= READY_OR_MAX {
            (1..self.ii).for_each(&mut put);
        }
        r.iter()
            .enumerate()
            .skip(1)
            .filter(|(_, b)| **b)
            .map(|(t, _)| t as u32)
            .collect()
    }

    /// The control plan (see the module's documentation).
    pub fn control(&self) -> Control {
        let mut c = Control {
            ready_counter: self.ii >= 2 && self.ii - 1 > READY_OR_MAX,
            ..Default::default()
        };
        let mut ffs: Vec<u32> = Vec::new();
        let mut prev = 0u32;
        for t in self.read_taps() {
            let d = t - prev;
            if self.ii >= STRETCH_COUNTER_MIN && d >= STRETCH_COUNTER_MIN {
                // k counters of at most II taps each, as even as they come
                let k = d.div_ceil(self.ii);
                let mut at = prev;
                for j in 0..k {
                    let len = d / k + u32::from(j < d % k);
                    c.stretches.push((at, len + 1));
                    at += len;
                }
            } else {
                ffs.extend(prev + 1..=t);
            }
            prev = t;
        }
        for t in ffs {
            match c.runs.last_mut() {
                Some(r) if r.1 + 1 == t => r.1 = t,
                _ => c.runs.push((t, t)),
            }
        }
        let mut shared = BTreeSet::new();
        for id in self.graph.node_indices() {
            match &self.graph[id].op {
                Op::Phase { base, n } if self.phase_counted(*n) => {
                    shared.insert((*base, *n));
                }
                Op::Mux { .. } => {
                    if let Some(w) = self.mux_window(id) {
                        shared.insert(w);
                    }
                }
                _ => {}
            }
        }
        let mut top: BTreeSet<(u32, u32)> = c.stretches.iter().copied().collect();
        if c.ready_counter {
            top.insert((0, self.ii));
        }
        c.top_counters = top.difference(&shared).copied().collect();
        c.counters = top.union(&shared).copied().collect();
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counter_widths() {
        assert_eq!(counter_bits(1), 1);
        assert_eq!(counter_bits(2), 1);
        assert_eq!(counter_bits(3), 2);
        assert_eq!(counter_bits(8), 3);
        assert_eq!(counter_bits(9), 4);
        assert_eq!(counter_bits(1552), 11);
    }

    #[test]
    fn sources_of_taps() {
        let c = Control {
            runs: vec![(1, 3), (40, 41)],
            stretches: vec![(3, 20), (22, 18)],
            ..Default::default()
        };
        assert_eq!(c.source(0), Some(TapSource::Accept));
        assert_eq!(c.source(2), Some(TapSource::Ff { run: 1 }));
        assert_eq!(c.source(41), Some(TapSource::Ff { run: 40 }));
        assert_eq!(c.source(22), Some(TapSource::Counter { base: 3, n: 20 }));
        // the second stretch ends where the flip-flop run (40, 41) starts
        assert_eq!(c.source(39), Some(TapSource::Counter { base: 22, n: 18 }));
        assert_eq!(c.source(10), None);
        assert_eq!(c.pipe_ffs(), 5);
    }
}
