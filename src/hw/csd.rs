//! Canonical signed digits: w = Σ d_k 2^k with d_k ∈ {−1, 0, 1} and no two adjacent non-zero
//! digits — the fewest additions for a constant multiplier built from shifts.

/// Non-zero digits of `w` as (bit position, negative), lowest first.
pub fn csd(w: i128) -> Vec<(u32, bool)> {
    let mut out = Vec::new();
    let mut v = w;
    let mut k = 0u32;
    while v != 0 {
        if v & 1 != 0 {
            // digit is +1 when v ≡ 1 (mod 4), −1 when v ≡ 3 (mod 4)
            let d: i128 = if v & 3 == 1 { 1 } else { -1 };
            out.push((k, d < 0));
            v -= d;
        }
        v >>= 1;
        k += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn digits_reconstruct_and_are_canonical() {
        for w in -5000i128..5000 {
            let d = csd(w);
            let v: i128 = d
                .iter()
                .map(|&(k, n)| if n { -(1i128 << k) } else { 1i128 << k })
                .sum();
            assert_eq!(v, w);
            for p in d.windows(2) {
                assert!(p[1].0 > p[0].0 + 1, "adjacent digits for {w}");
            }
        }
        assert_eq!(csd(7), vec![(0, true), (3, false)]);
        assert_eq!(csd(i128::from(i64::MIN)).len(), 1);
    }
}
