//! The stream: which vector is on in_data in every cycle, when in_valid and rst are high, and
//! when each vector must be taken and its result appear. Computed once; the interpreter and the
//! RTL testbench replay it cycle by cycle, so both see exactly the same stimulus.
//!
//! Shape: the stream is cut into chunks (so the interpreter can run them on several threads).
//! A chunk opens with one reset cycle, offers its vectors back to back (in_valid held high until
//! in_ready takes the vector, so at II > 1 a vector waits), with 1–5 idle cycles before about
//! 10% of the vectors, and closes with enough idle cycles for every result to come out. Once in
//! the stream, in the middle, a reset is asserted while vectors are in flight (with in_valid held
//! high for the next vector during the reset cycle, which must not take it): the vectors in
//! flight produce no result and are offered again after the reset.
//!
//! The expected handshake is the contract of the generated module: in_ready is low during reset
//! and for II − 1 cycles after each accept, high otherwise; a vector taken at cycle t gives its
//! result at t + LATENCY unless a reset comes at a cycle r with t < r < t + LATENCY.

use super::vectors::SplitMix;
use std::collections::VecDeque;

pub const CTL_RST: u32 = 1 << 31;
pub const CTL_VALID: u32 = 1 << 30;
pub const CTL_ACCEPT: u32 = 1 << 29;
pub const CTL_INDEX: u32 = (1 << 29) - 1;

/// One offer of a vector that the module takes.
#[derive(Clone, Debug)]
pub struct Instance {
    /// Index into the vector set.
    pub vec: usize,
    /// Cycle at which in_valid && in_ready take it.
    pub accept: u64,
    /// Cycle at which its result is due (None: a reset discards it).
    pub due: Option<u64>,
}

#[derive(Clone, Debug)]
pub struct Chunk {
    pub cycles: std::ops::Range<u64>,
    pub instances: std::ops::Range<usize>,
}

pub struct Schedule {
    /// One control word per cycle (CTL_* bits, vector index in the low bits).
    pub ctl: Vec<u32>,
    pub instances: Vec<Instance>,
    pub chunks: Vec<Chunk>,
    /// Cycles of the mid-stream resets.
    pub resets: Vec<u64>,
}

impl Schedule {
    pub fn cycles(&self) -> u64 {
        self.ctl.len() as u64
    }
    /// The instances that give a result, in order (their due cycles increase).
    pub fn expected(&self) -> impl Iterator<Item = (usize, &Instance)> {
        self.instances
            .iter()
            .enumerate()
            .filter(|(_, i)| i.due.is_some())
    }
}

/// Builds the stream for `n` vectors.
pub fn build(n: usize, ii: u32, latency: u32, drain: u32, seed: u64) -> Schedule {
    assert!(n <= CTL_INDEX as usize, "too many vectors for one stream");
    let ii = ii.max(1) as u64;
    let lat = latency as u64;
    let mut rng = SplitMix(seed ^ 0x5EED_57AE_A11D_0001);
    let mut ctl: Vec<u32> = Vec::with_capacity(n * ii as usize + n / 8 + 64);
    let mut instances: Vec<Instance> = Vec::with_capacity(n + 64);
    let mut chunks = Vec::new();
    let mut resets = Vec::new();
    let per_chunk = n.div_ceil(8).clamp(1024, 65536);
    let mid = n / 2;
    let mut k0 = 0usize;
    while k0 < n || (n == 0 && chunks.is_empty()) {
        let k1 = (k0 + per_chunk).min(n);
        let c0 = ctl.len() as u64;
        let i0 = instances.len();
        ctl.push(CTL_RST);
        let mut last_accept: Option<u64> = None;
        let mut queue: VecDeque<usize> = (k0..k1).collect();
        let mut after_reset = false;
        while let Some(v) = queue.pop_front() {
            let gap = if !after_reset && rng.chance(1, 10) {
                1 + rng.below(5)
            } else {
                0
            };
            after_reset = false;
            ctl.resize(ctl.len() + gap as usize, 0);
            let now = ctl.len() as u64;
            let accept = match last_accept {
                Some(a) => now.max(a + ii),
                None => now,
            };
            for _ in now..accept {
                ctl.push(CTL_VALID | v as u32);
            }
            ctl.push(CTL_VALID | CTL_ACCEPT | v as u32);
            last_accept = Some(accept);
            instances.push(Instance {
                vec: v,
                accept,
                due: Some(accept + lat),
            });
            if v == mid && resets.is_empty() && lat >= 1 {
                // reset while vectors are in flight
                let idle = rng.below(lat.max(1));
                ctl.resize(ctl.len() + idle as usize, 0);
                let r = ctl.len() as u64;
                resets.push(r);
                let mut redo = Vec::new();
                for inst in instances[i0..].iter_mut() {
                    if inst.accept < r && r < inst.accept + lat {
                        inst.due = None;
                        redo.push(inst.vec);
                    }
                }
                for &w in redo.iter().rev() {
                    queue.push_front(w);
                }
                // in_valid stays high for the next vector during the reset: it must not be taken
                ctl.push(match queue.front() {
                    Some(&w) => CTL_RST | CTL_VALID | w as u32,
                    None => CTL_RST,
                });
                last_accept = None;
                after_reset = true;
            }
        }
        ctl.resize(ctl.len() + drain as usize, 0);
        chunks.push(Chunk {
            cycles: c0..ctl.len() as u64,
            instances: i0..instances.len(),
        });
        k0 = k1;
        if n == 0 {
            break;
        }
    }
    Schedule {
        ctl,
        instances,
        chunks,
        resets,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handshake_and_reset() {
        let s = build(3000, 3, 7, 9, 1);
        // every vector gives a result exactly once
        let mut seen = vec![0u32; 3000];
        for (_, i) in s.expected() {
            seen[i.vec] += 1;
        }
        assert!(seen.iter().all(|&c| c == 1));
        assert_eq!(s.resets.len(), 1);
        // accepts are II apart within a chunk, and marked in the control words
        for w in s.instances.windows(2) {
            if s.resets
                .iter()
                .all(|&r| !(w[0].accept < r && r < w[1].accept))
            {
                assert!(w[1].accept >= w[0].accept + 3 || w[1].accept > w[0].accept + 9);
            }
        }
        for i in &s.instances {
            let c = s.ctl[i.accept as usize];
            assert_eq!(
                c & (CTL_VALID | CTL_ACCEPT | CTL_RST),
                CTL_VALID | CTL_ACCEPT
            );
            assert_eq!((c & CTL_INDEX) as usize, i.vec);
        }
        let r = s.resets[0] as usize;
        assert!(s.ctl[r] & CTL_RST != 0);
    }
}
