//! Common subexpressions across a dense layer's whole constant matrix: a greedy search for the
//! pair of terms (two sources at a relative shift and sign) that the units' sums share most,
//! made into one adder, until no pair occurs twice (`share_search`, on plain term lists), and
//! the shared adders built into the datapath (`share_pairs`).

use super::*;

/// Most nested adders a shared subexpression may have (the per-unit trees above them add their
/// own levels; deeper sharing saves adders but lengthens the path).
const SHARE_DEPTH: u32 = 3;

/// Pair key of two terms of one sum: (first source, second source, shift of the second relative
/// to the first, opposite signs).
type PairKey = (u32, u32, i64, bool);

/// A fast multiplicative hasher (the one rustc uses for its own tables) for the builder's maps,
/// which hash small integer keys millions of times. Only lookups and order-independent choices
/// (a maximum with a total tie-break) read these maps, so the hasher cannot change the netlist.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher(u64);

impl FxHasher {
    #[inline(always)]
    fn add(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

impl std::hash::Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for c in bytes.chunks(8) {
            let mut b = [0u8; 8];
            b[..c.len()].copy_from_slice(c);
            self.add(u64::from_le_bytes(b));
        }
    }
    fn write_u8(&mut self, v: u8) {
        self.add(v as u64);
    }
    fn write_u16(&mut self, v: u16) {
        self.add(v as u64);
    }
    fn write_u32(&mut self, v: u32) {
        self.add(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.add(v);
    }
    fn write_usize(&mut self, v: usize) {
        self.add(v as u64);
    }
}

type FxBuild = std::hash::BuildHasherDefault<FxHasher>;
pub(super) type FxMap<K, V> = std::collections::HashMap<K, V, FxBuild>;

/// Pair counts by packed key.
type KeyMap<V> = FxMap<u64, V>;

/// A pair key packed into one word (sources below 2^24, relative shifts within ±2^14).
fn pack(k: PairKey) -> u64 {
    ((k.0 as u64) << 40)
        | ((k.1 as u64 & 0xff_ffff) << 16)
        | (((k.2 + (1 << 14)) as u64 & 0x7fff) << 1)
        | k.3 as u64
}

/// Priority of a pair that occurs `c` times: each occurrence saves an adder, and a wide relative
/// shift makes the shared sum (and every adder above it) wider, so two shift positions weigh
/// about as much as one occurrence. Measured on the paper models' matrices (docs/qor.md).
fn score(c: u32, k: PairKey) -> i64 {
    2 * c as i64 - k.2.abs()
}

/// Pair counts over the live terms of all units, kept up to date as pairs are replaced.
struct PairCounts {
    /// per key: the pairs of eligible terms (two terms of one sum), overlapping ones included,
    /// and the units where the key has occurred (may hold units where it no longer does)
    counts: KeyMap<(u32, Units)>,
    /// (count, key) pushed whenever a count rises to 2 or more; stale entries are skipped
    heap: std::collections::BinaryHeap<(
        i64,
        u32,
        std::cmp::Reverse<u64>,
        std::cmp::Reverse<PairKey>,
    )>,
}

/// The units where a key has occurred, in the order they were counted: most keys occur in one
/// unit only, and are kept without an allocation.
#[derive(Default, Clone)]
enum Units {
    #[default]
    None,
    One(u32),
    Many(Vec<u32>),
}

impl Units {
    fn push(&mut self, u: u32) {
        match self {
            Units::None => *self = Units::One(u),
            Units::One(v) if *v == u => {}
            Units::One(v) => *self = Units::Many(vec![*v, u]),
            Units::Many(vs) => {
                if vs.last() != Some(&u) {
                    vs.push(u);
                }
            }
        }
    }
    fn to_vec(&self) -> Vec<u32> {
        match self {
            Units::None => vec![],
            Units::One(v) => vec![*v],
            Units::Many(vs) => vs.clone(),
        }
    }
}

impl PairCounts {
    fn inc(&mut self, k: PairKey, unit: u32, push: bool) {
        let (c, us) = self.counts.entry(pack(k)).or_default();
        *c += 1;
        us.push(unit);
        if push && *c >= 2 {
            let c = *c;
            self.heap.push((
                score(c, k),
                c,
                std::cmp::Reverse(k.2.unsigned_abs()),
                std::cmp::Reverse(k),
            ));
        }
    }
    /// Counts a pair without pushing it; true when the key is new.
    fn inc_new(&mut self, k: PairKey, unit: u32) -> bool {
        let (c, us) = self.counts.entry(pack(k)).or_default();
        *c += 1;
        us.push(unit);
        *c == 1
    }
    fn dec(&mut self, k: PairKey) {
        let p = pack(k);
        if let Some((c, _)) = self.counts.get_mut(&p) {
            *c -= 1;
            if *c == 0 {
                self.counts.remove(&p);
            }
        }
    }
    fn count(&self, k: PairKey) -> Option<u32> {
        self.counts.get(&pack(k)).map(|e| e.0)
    }
}

/// A term of the sharing search: (source ordinal, shift, negated).
type ATerm = (u32, u32, bool);

/// One shared adder chosen by the search: the pair key (in source ordinals; the adder itself
/// becomes ordinal `n_sources + step index`) and its occurrences: (unit, first term, second
/// term, shift and sign of the replacing term).
struct ShareStep {
    key: PairKey,
    hits: Vec<(usize, usize, usize, u32, bool)>,
}

fn apair_key(t1: &ATerm, t2: &ATerm) -> (PairKey, u32, bool) {
    let (p, q) = if (t1.0, t1.1) <= (t2.0, t2.1) {
        (t1, t2)
    } else {
        (t2, t1)
    };
    (
        (p.0, q.0, q.1 as i64 - p.1 as i64, p.2 != q.2),
        p.1.min(q.1),
        p.2,
    )
}

/// Greedy common-subexpression search over the terms of all units of a layer (pairs of terms,
/// across inputs and units): the pair of sources at a relative shift and sign that occurs most
/// often becomes one adder that all those sums read, until no pair occurs twice. Pair counts
/// are updated incrementally, so a step costs the size of the sums it touches, not of the
/// whole matrix. `room[s]` is how many shared adders may still be nested above source `s`
/// (at most `SHARE_DEPTH`; 0 for constants, which take no part, and for values that come too
/// late in the cycle); a shared adder has one level less than the least of its operands.
/// Ties go to the smallest key, so the result depends only on the terms and the rooms.
fn share_search(units: &[Vec<ATerm>], room: &[u32]) -> Vec<ShareStep> {
    // room per source ordinal (the shared adders get the ordinals after the sources)
    let mut depth: Vec<u32> = room.to_vec();
    let eligible = |depth: &[u32], t: &ATerm| depth.get(t.0 as usize).copied().unwrap_or(0) > 0;
    let mut live: Vec<Vec<Option<ATerm>>> = units
        .iter()
        .map(|ts| ts.iter().copied().map(Some).collect())
        .collect();
    let mut pc = PairCounts {
        counts: Default::default(),
        heap: Default::default(),
    };
    // the keys in the order they first occur, to seed the heap once
    let mut first: Vec<PairKey> = Vec::new();
    for (u, ts) in live.iter().enumerate() {
        let el: Vec<&ATerm> = ts
            .iter()
            .flatten()
            .filter(|t| eligible(&depth, t))
            .collect();
        for i in 0..el.len() {
            for j in i + 1..el.len() {
                let k = apair_key(el[i], el[j]).0;
                if pc.inc_new(k, u as u32) {
                    first.push(k);
                }
            }
        }
    }
    for k in first {
        if let Some(c) = pc.count(k).filter(|&c| c >= 2) {
            pc.heap.push((
                score(c, k),
                c,
                std::cmp::Reverse(k.2.unsigned_abs()),
                std::cmp::Reverse(k),
            ));
        }
    }
    let mut steps: Vec<ShareStep> = Vec::new();
    while let Some((_, c, _, std::cmp::Reverse(key))) = pc.heap.pop() {
        match pc.count(key) {
            Some(now) if now == c => {}
            // counts only fall without a push: a stale entry stands for the key's lower count
            Some(now) if now >= 2 => {
                pc.heap.push((
                    score(now, key),
                    now,
                    std::cmp::Reverse(key.2.unsigned_abs()),
                    std::cmp::Reverse(key),
                ));
                continue;
            }
            _ => continue,
        }
        // non-overlapping occurrences, unit by unit
        let mut us = pc
            .counts
            .get(&pack(key))
            .map(|e| e.1.to_vec())
            .unwrap_or_default();
        us.sort_unstable();
        us.dedup();
        let mut hits: Vec<(usize, usize, usize, u32, bool)> = Vec::new();
        for &u in &us {
            let ts = &live[u as usize];
            // candidates: the live terms on the key's two sources
            let on: Vec<usize> = (0..ts.len())
                .filter(|&i| {
                    ts[i].is_some_and(|t| (t.0 == key.0 || t.0 == key.1) && eligible(&depth, &t))
                })
                .collect();
            let mut used = vec![false; on.len()];
            for x in 0..on.len() {
                if used[x] {
                    continue;
                }
                let ti = ts[on[x]].expect("live");
                for y in x + 1..on.len() {
                    if used[y] {
                        continue;
                    }
                    let (k, base, neg) = apair_key(&ti, &ts[on[y]].expect("live"));
                    if k == key {
                        used[x] = true;
                        used[y] = true;
                        hits.push((u as usize, on[x], on[y], base, neg));
                        break;
                    }
                }
            }
        }
        if hits.len() < 2 {
            // the count held overlapping pairs only; it comes back if it rises again
            continue;
        }
        let node = depth.len() as u32;
        depth.push(depth[key.0 as usize].min(depth[key.1 as usize]) - 1);
        for &(u, i, j, base, neg) in &hits {
            let ts = &mut live[u];
            let ti = ts[i].take().expect("live term");
            let tj = ts[j].take().expect("live term");
            pc.dec(apair_key(&ti, &tj).0);
            let others: Vec<ATerm> = ts
                .iter()
                .flatten()
                .copied()
                .filter(|t| eligible(&depth, t))
                .collect();
            for t in &others {
                pc.dec(apair_key(&ti, t).0);
                pc.dec(apair_key(&tj, t).0);
            }
            let nt = (node, base, neg);
            if eligible(&depth, &nt) {
                for t in &others {
                    pc.inc(apair_key(&nt, t).0, u as u32, true);
                }
            }
            ts.push(Some(nt));
        }
        steps.push(ShareStep { key, hits });
    }
    steps
}

/// Searches done in this process, by their terms: a layer's LUT option is built several times
/// (both adder styles, priced again, the chosen design), and the search only depends on the
/// terms.
type ShareMemo = std::collections::HashMap<
    (Vec<Vec<ATerm>>, Vec<u32>),
    std::sync::Arc<std::sync::OnceLock<std::sync::Arc<Vec<ShareStep>>>>,
>;
static SHARE_MEMO: std::sync::LazyLock<std::sync::Mutex<ShareMemo>> =
    std::sync::LazyLock::new(Default::default);

/// Common subexpressions across a layer's whole constant matrix (see `share_search`): the
/// shared adders are built and replace their pairs in the units' terms.
pub(super) fn share_pairs(
    b: &mut Builder,
    units: &mut [Option<UnitTerms>],
    layer: usize,
    label: &str,
    adders: &mut u32,
) {
    // sources numbered in the order they first occur
    let mut ord: FxMap<NodeId, u32> = Default::default();
    let mut srcs: Vec<NodeId> = Vec::new();
    let mut abs: Vec<Vec<ATerm>> = Vec::new();
    for u in units.iter() {
        let mut v = Vec::new();
        if let Some((_, ts)) = u {
            for (t, _) in ts {
                let o = *ord.entry(t.src).or_insert_with(|| {
                    srcs.push(t.src);
                    srcs.len() as u32 - 1
                });
                v.push((o, t.shift, t.neg));
            }
        }
        abs.push(v);
    }
    // the shared adders over a source fit the cycle after the source's arrival (each level
    // an adder a little wider than the source, driving a few sums)
    let mut arrival: FxMap<NodeId, f64> = Default::default();
    for (_, ts) in units.iter().flatten() {
        for (t, a) in ts {
            let e = arrival.entry(t.src).or_insert(0.0);
            *e = e.max(*a);
        }
    }
    let room: Vec<u32> = srcs
        .iter()
        .map(|&n| {
            if matches!(b.g[n].op, Op::Const { .. }) {
                return 0;
            }
            let level = b.t_add(b.g[n].width + 3) + b.dev.fanout(4);
            let left = b.avail - arrival.get(&n).copied().unwrap_or(0.0);
            ((left / level).floor().max(0.0) as u32).min(SHARE_DEPTH)
        })
        .collect();
    let key = (abs, room);
    // one search per matrix: a thread asking for a matrix another is searching waits for it
    let cell = SHARE_MEMO
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .entry(key.clone())
        .or_default()
        .clone();
    let steps = cell
        .get_or_init(|| std::sync::Arc::new(share_search(&key.0, &key.1)))
        .clone();
    let mut live: Vec<Vec<Option<(Term, f64)>>> = units
        .iter_mut()
        .map(|u| match u {
            Some((_, ts)) => std::mem::take(ts).into_iter().map(Some).collect(),
            None => Vec::new(),
        })
        .collect();
    for (made, st) in steps.iter().enumerate() {
        let (s1, s2, dsh, sub) = st.key;
        let (s1, s2) = (srcs[s1 as usize], srcs[s2 as usize]);
        let (sh1, sh2) = if dsh >= 0 {
            (0u32, dsh as u32)
        } else {
            ((-dsh) as u32, 0u32)
        };
        let terms = vec![
            Term {
                src: s1,
                shift: sh1,
                neg: false,
            },
            Term {
                src: s2,
                shift: sh2,
                neg: sub,
            },
        ];
        let iv = terms.iter().fold((0i128, 0i128), |acc, t| {
            let ti = term_iv(b.ivl(t.src), t.shift, t.neg);
            (acc.0 + ti.0, acc.1 + ti.1)
        });
        let w = signed_width(iv.0, iv.1);
        let c = b.cycle(s1).max(b.cycle(s2));
        let node = b.add_w(
            Op::Add { terms },
            iv,
            w,
            true,
            Some(layer),
            c,
            format!("{label}{made}"),
        );
        srcs.push(node);
        *adders += 1;
        for &(u, i, j, base, neg) in &st.hits {
            let ts = &mut live[u];
            let (_, ai) = ts[i].take().expect("live term");
            let (_, aj) = ts[j].take().expect("live term");
            ts.push(Some((
                Term {
                    src: node,
                    shift: base,
                    neg,
                },
                ai.max(aj) + b.t_add(w) + b.dev.fanout(st.hits.len()),
            )));
        }
    }
    for (u, ts) in units.iter_mut().zip(live) {
        if let Some((_, dst)) = u {
            *dst = ts.into_iter().flatten().collect();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::Lcg;
    use super::*;

    /// The units' sums after the search's steps, with `x` the values of the sources (the shared
    /// adders get the ordinals after them); checks that every hit replaces the key's pair.
    fn eval_shared(units: &[Vec<ATerm>], steps: &[ShareStep], x: &[i128]) -> Vec<i128> {
        let mut vals = x.to_vec();
        let mut live: Vec<Vec<Option<ATerm>>> = units
            .iter()
            .map(|ts| ts.iter().copied().map(Some).collect())
            .collect();
        for st in steps {
            let (s1, s2, dsh, sub) = st.key;
            let (sh1, sh2) = if dsh >= 0 {
                (0, dsh as u32)
            } else {
                ((-dsh) as u32, 0)
            };
            let v2 = vals[s2 as usize] << sh2;
            vals.push((vals[s1 as usize] << sh1) + if sub { -v2 } else { v2 });
            let node = vals.len() as u32 - 1;
            for &(u, i, j, base, neg) in &st.hits {
                let ti = live[u][i].take().expect("a hit on a live term");
                let tj = live[u][j].take().expect("a hit on a live term");
                assert_eq!(apair_key(&ti, &tj), (st.key, base, neg));
                live[u].push(Some((node, base, neg)));
            }
        }
        live.iter()
            .map(|ts| {
                ts.iter()
                    .flatten()
                    .map(|&(s, sh, neg)| {
                        let v = vals[s as usize] << sh;
                        if neg { -v } else { v }
                    })
                    .sum()
            })
            .collect()
    }

    fn sums(units: &[Vec<ATerm>], x: &[i128]) -> Vec<i128> {
        eval_shared(units, &[], x)
    }

    #[test]
    fn a_repeated_pair_is_shared_once() {
        // x0 + 2·x1 in unit 0, and (x0 + 2·x1)·4 in unit 1
        let units = vec![
            vec![(0, 0, false), (1, 1, false)],
            vec![(0, 2, false), (1, 3, false), (2, 0, false)],
            vec![(2, 0, true)],
        ];
        let steps = share_search(&units, &[SHARE_DEPTH; 3]);
        assert_eq!(steps.len(), 1);
        assert_eq!(steps[0].key, (0, 1, 1, false));
        let hit_units: Vec<usize> = steps[0].hits.iter().map(|h| h.0).collect();
        assert_eq!(hit_units, vec![0, 1]);
        // the replacing terms keep each unit's weight
        assert_eq!(steps[0].hits[0].3, 0);
        assert_eq!(steps[0].hits[1].3, 2);
        let x = [5, -3, 7];
        assert_eq!(eval_shared(&units, &steps, &x), sums(&units, &x));
    }

    #[test]
    fn opposite_signs_and_fixed_sources() {
        // x0 − x1 twice (once negated as a whole: −x0 + x1)
        let units = vec![
            vec![(0, 0, false), (1, 0, true)],
            vec![(0, 1, true), (1, 1, false)],
        ];
        let steps = share_search(&units, &[SHARE_DEPTH, SHARE_DEPTH]);
        assert_eq!(steps.len(), 1);
        assert_eq!(steps[0].key, (0, 1, 0, true));
        assert!(steps[0].hits[1].4, "the second unit reads the pair negated");
        let x = [9, 4];
        assert_eq!(eval_shared(&units, &steps, &x), sums(&units, &x));
        // a constant source takes no part
        assert!(share_search(&units, &[0, SHARE_DEPTH]).is_empty());
    }

    #[test]
    fn nothing_to_share_without_a_repeat() {
        let units = vec![
            vec![(0, 0, false), (1, 0, false)],
            vec![(0, 0, false), (1, 1, false)],
        ];
        assert!(share_search(&units, &[SHARE_DEPTH, SHARE_DEPTH]).is_empty());
    }

    #[test]
    fn sharing_keeps_every_sum_on_random_matrices() {
        let mut r = Lcg(12345);
        let mut shared = 0;
        for case in 0..40 {
            let n_src = 2 + r.next(7) as usize;
            let n_units = 1 + r.next(10) as usize;
            let units: Vec<Vec<ATerm>> = (0..n_units)
                .map(|_| {
                    (0..r.next(9))
                        .map(|_| {
                            (
                                r.next(n_src as u64) as u32,
                                r.next(5) as u32,
                                r.next(2) == 1,
                            )
                        })
                        .collect()
                })
                .collect();
            // a constant (room 0) on some cases, a late source (room 1) on others
            let room: Vec<u32> = (0..n_src)
                .map(|s| match (s, case % 3) {
                    (0, 0) => 0,
                    (1, 1) => 1,
                    _ => SHARE_DEPTH,
                })
                .collect();
            let steps = share_search(&units, &room);
            shared += steps.len();
            // each step replaces at least two pairs by one adder, never nested deeper than its
            // sources' room (a constant's is 0: it takes no part)
            // (per node: the longest path down to each source, which must not exceed its room)
            let mut paths: Vec<Vec<Option<u32>>> = (0..n_src)
                .map(|s| (0..n_src).map(|v| (v == s).then_some(0)).collect())
                .collect();
            for st in &steps {
                assert!(st.hits.len() >= 2);
                let (a, b) = (st.key.0 as usize, st.key.1 as usize);
                let p: Vec<Option<u32>> = (0..n_src)
                    .map(|v| paths[a][v].max(paths[b][v]).map(|d| d + 1))
                    .collect();
                for (v, d) in p.iter().enumerate() {
                    if let Some(d) = d {
                        assert!(*d <= room[v], "case {case}: {d} levels over source {v}");
                    }
                }
                paths.push(p);
            }
            // the same terms give the same steps
            let again = share_search(&units, &room);
            assert_eq!(
                again
                    .iter()
                    .map(|s| (s.key, s.hits.clone()))
                    .collect::<Vec<_>>(),
                steps
                    .iter()
                    .map(|s| (s.key, s.hits.clone()))
                    .collect::<Vec<_>>()
            );
            for _ in 0..8 {
                let x: Vec<i128> = (0..n_src).map(|_| r.next(2001) as i128 - 1000).collect();
                assert_eq!(
                    eval_shared(&units, &steps, &x),
                    sums(&units, &x),
                    "case {case}"
                );
            }
        }
        assert!(
            shared > 10,
            "the matrices share something ({shared} adders)"
        );
    }
}
