//! Order statistics of samples: the one quantile of the bench (tables, comparisons, figures,
//! solve-time summaries).

/// Linear-interpolation quantile (`p` in [0, 1], clamped) of sorted finite values — the sample
/// quantile of Hyndman & Fan's definition 7 (R's and NumPy's default); None when empty.
pub fn quantile(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let h = p.clamp(0.0, 1.0) * (n - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}
