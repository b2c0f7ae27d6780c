//! Resonance peaks of a length sweep: samples that exceed both neighbours and `ratio` times
//! the median of the sweep. Near a resonance of Eq. 27 the response grows like
//! `1 / |1 - (n w / w_i)^2 + 2 i zeta|`, so a peak of a sampled sweep lies within one step of
//! the resonant length when the step resolves the half-power width `2 zeta l`.

/// A local maximum of a sampled response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Index in the sweep.
    pub index: usize,
    /// Abscissa (e.g. length in metres).
    pub x: f64,
    /// Value.
    pub value: f64,
}

/// Local maxima of `values` (strictly above the left and at least the right neighbour) above
/// `ratio` times the median, in order of `xs`.
pub fn resonance_peaks(xs: &[f64], values: &[f64], ratio: f64) -> Vec<Peak> {
    let n = xs.len().min(values.len());
    if n < 3 {
        return Vec::new();
    }
    let mut sorted: Vec<f64> = values[..n].to_vec();
    sorted.sort_by(f64::total_cmp);
    let threshold = ratio * sorted[n / 2];
    (1..n - 1)
        .filter(|&k| {
            values[k] > values[k - 1] && values[k] >= values[k + 1] && values[k] > threshold
        })
        .map(|k| Peak {
            index: k,
            x: xs[k],
            value: values[k],
        })
        .collect()
}
