//! The stream: which vector is on in_data in every cycle, when in_valid and rst are high, and
//! when each vector must be taken and its result appear. Computed once; the interpreter and the
//! RTL testbench replay it cycle by cycle, so both see exactly the same stimulus.
//!
//! Shape: the stream is cut into chunks, and the chunks into groups of up to `lanes`
//! consecutive chunks (so the interpreter can run a group's chunks as lanes of one simulation,
//! and groups on several threads). Every chunk opens with one reset cycle and closes with enough
//! idle cycles for every result to come out. The chunks of a group share one timing pattern:
//! the same control bits (rst, in_valid, accept) in every cycle, each chunk with its own vectors
//! (chunk j of a group of m vectors per chunk offers the group's vectors j·m .. (j+1)·m, in the
//! same order). A pattern offers its vectors back to back (in_valid held high until in_ready
//! takes the vector, so at II > 1 a vector waits), with 1–5 idle cycles before about 10% of the
//! vectors; each group draws its own pattern. In the group in the middle of the stream, at its
//! middle vector, a reset is asserted while vectors are in flight (so in each of its chunks; with
//! in_valid held high for the next vector during the reset cycle, which must not take it): the
//! vectors in flight produce no result and are offered again after the reset. The vectors are
//! split as lanes × q + r: q per lane in the full groups, then one last group of r chunks of one
//! vector each.
//!
//! The expected handshake is the contract of the generated module: in_ready is low during reset
//! and for II − 1 cycles after each accept, high otherwise; a vector taken at cycle t gives its
//! result at t + LATENCY unless a reset comes at a cycle r with t < r < t + LATENCY.

use super::stimulus::SplitMix;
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
    /// Runs of consecutive chunks with the same control bits in every cycle (indices into
    /// `chunks`).
    pub groups: Vec<std::ops::Range<usize>>,
    /// Cycles of the mid-stream resets (one per chunk of the group that has them).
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

/// One chunk's timing: control words with a position (0..m, in the chunk's own vectors) in the
/// low bits, and the offers taken (position, accept and due cycles relative to the chunk).
struct Pattern {
    ctl: Vec<u32>,
    taken: Vec<(usize, u64, Option<u64>)>,
    /// cycle of the reset in the chunk, if any
    reset: Option<u64>,
}

fn pattern(
    m: usize,
    ii: u64,
    lat: u64,
    drain: u32,
    reset_at: Option<usize>,
    rng: &mut SplitMix,
) -> Pattern {
    let mut ctl: Vec<u32> = Vec::with_capacity(m * ii as usize + m / 8 + drain as usize + 8);
    let mut taken: Vec<(usize, u64, Option<u64>)> = Vec::with_capacity(m + 8);
    let mut reset = None;
    ctl.push(CTL_RST);
    let mut last_accept: Option<u64> = None;
    let mut queue: VecDeque<usize> = (0..m).collect();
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
        taken.push((v, accept, Some(accept + lat)));
        if Some(v) == reset_at && reset.is_none() && lat >= 1 {
            // reset while vectors are in flight
            let idle = rng.below(lat.max(1));
            ctl.resize(ctl.len() + idle as usize, 0);
            let r = ctl.len() as u64;
            reset = Some(r);
            let mut redo = Vec::new();
            for t in taken.iter_mut() {
                if t.1 < r && r < t.1 + lat {
                    t.2 = None;
                    redo.push(t.0);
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
    Pattern { ctl, taken, reset }
}

/// Builds the stream for `n` vectors in groups of up to `lanes` chunks.
pub fn build(n: usize, ii: u32, latency: u32, drain: u32, seed: u64, lanes: usize) -> Schedule {
    assert!(n <= CTL_INDEX as usize, "too many vectors for one stream");
    let lanes = lanes.max(1);
    let ii = ii.max(1) as u64;
    let lat = latency as u64;
    let mut rng = SplitMix(seed ^ 0x5EED_57AE_A11D_0001);
    // (first vector, chunks, vectors per chunk) of each group
    let (q, r) = (n / lanes, n % lanes);
    let per_lane = q.div_ceil(8).clamp(64, 8192);
    let full = q.div_ceil(per_lane);
    let mut plan: Vec<(usize, usize, usize)> = Vec::new();
    let mut base = 0usize;
    for g in 0..full {
        let m = q / full + usize::from(g < q % full);
        plan.push((base, lanes, m));
        base += lanes * m;
    }
    if r > 0 || plan.is_empty() {
        plan.push((base, r, usize::from(r > 0)));
    }
    let reset_group = if full > 0 { full / 2 } else { plan.len() - 1 };
    let mut ctl: Vec<u32> = Vec::with_capacity(n * ii as usize + n / 8 + 64);
    let mut instances: Vec<Instance> = Vec::with_capacity(n + 64);
    let mut chunks = Vec::new();
    let mut groups = Vec::new();
    let mut resets = Vec::new();
    for (g, &(base, w, m)) in plan.iter().enumerate() {
        let reset_at = (g == reset_group && m > 0).then_some(m / 2);
        let p = pattern(m, ii, lat, drain, reset_at, &mut rng);
        let g0 = chunks.len();
        // a group of no vectors (n = 0) is one chunk of reset and idle cycles
        for j in 0..w.max(1) {
            let first = (base + j * m) as u32;
            let c0 = ctl.len() as u64;
            let i0 = instances.len();
            ctl.extend(p.ctl.iter().map(|&c| {
                if c & CTL_VALID != 0 {
                    (c & !CTL_INDEX) | (first + (c & CTL_INDEX))
                } else {
                    c
                }
            }));
            instances.extend(p.taken.iter().map(|&(v, a, d)| Instance {
                vec: first as usize + v,
                accept: c0 + a,
                due: d.map(|d| c0 + d),
            }));
            if let Some(r) = p.reset {
                resets.push(c0 + r);
            }
            chunks.push(Chunk {
                cycles: c0..ctl.len() as u64,
                instances: i0..instances.len(),
            });
        }
        groups.push(g0..chunks.len());
    }
    Schedule {
        ctl,
        instances,
        chunks,
        groups,
        resets,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(n: usize, ii: u32, lat: u32, lanes: usize) -> Schedule {
        let s = build(n, ii, lat, lat + 2, 1, lanes);
        // every vector gives a result exactly once
        let mut seen = vec![0u32; n];
        for (_, i) in s.expected() {
            seen[i.vec] += 1;
        }
        assert!(seen.iter().all(|&c| c == 1), "{n} vectors, {lanes} lanes");
        // accepts are II apart within a chunk (or a reset lies between them), and marked in the
        // control words
        for w in s.instances.windows(2) {
            if s.resets
                .iter()
                .all(|&r| !(w[0].accept < r && r < w[1].accept))
            {
                assert!(
                    w[1].accept >= w[0].accept + ii as u64
                        || w[1].accept > w[0].accept + lat as u64
                );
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
        for &r in &s.resets {
            assert!(s.ctl[r as usize] & CTL_RST != 0);
        }
        // the chunks of a group have the same control bits cycle for cycle, different vectors
        let flags = CTL_RST | CTL_VALID | CTL_ACCEPT;
        let mut covered = 0;
        for g in &s.groups {
            assert!(g.len() <= lanes.max(1));
            let c0 = &s.chunks[g.start];
            for c in &s.chunks[g.clone()] {
                assert_eq!(
                    c.cycles.end - c.cycles.start,
                    c0.cycles.end - c0.cycles.start
                );
                assert_eq!(s.ctl[c.cycles.start as usize], CTL_RST);
                for k in 0..(c.cycles.end - c.cycles.start) {
                    assert_eq!(
                        s.ctl[(c.cycles.start + k) as usize] & flags,
                        s.ctl[(c0.cycles.start + k) as usize] & flags
                    );
                }
            }
            assert_eq!(g.start, covered);
            covered = g.end;
        }
        assert_eq!(covered, s.chunks.len());
        s
    }

    #[test]
    fn handshake_and_reset() {
        let s = check(3000, 3, 7, 1);
        assert_eq!(s.resets.len(), 1);
        let s = check(3000, 3, 7, 16);
        // the reset is in every chunk of one full group
        assert_eq!(s.resets.len(), 16);
        assert!(s.groups.len() > 1);
        for (n, lanes) in [
            (0, 16),
            (1, 16),
            (15, 16),
            (17, 16),
            (100, 16),
            (10_000, 16),
            (999, 4),
        ] {
            let s = check(n, 36, 86, lanes);
            assert_eq!(!s.resets.is_empty(), n > 0, "{n} vectors");
        }
    }
}
