//! Summary statistics over trials: quantiles, mean and sd, and the Mann–Whitney U test.

use serde::Serialize;

/// Linear-interpolation quantile (type 7, as R and NumPy default) of unsorted data.
pub fn quantile(values: &[f64], q: f64) -> Option<f64> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| !v.is_nan()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f64::total_cmp);
    let position = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let below = position.floor() as usize;
    let above = position.ceil() as usize;
    let fraction = position - below as f64;
    Some(sorted[below] + (sorted[above] - sorted[below]) * fraction)
}

/// A trial's curve of (generation, evaluations so far, best fitness of the generation)
/// turned into (generation, evaluations so far, best fitness so far): the running maximum,
/// which is what a trial has found by then whatever its optimiser records per generation.
pub fn best_so_far(curve: &[(u32, u64, f64)]) -> Vec<(u32, u64, f64)> {
    let mut best = f64::NEG_INFINITY;
    curve
        .iter()
        .map(|&(generation, evaluations, fitness)| {
            if fitness > best {
                best = fitness;
            }
            (generation, evaluations, best)
        })
        .collect()
}

/// The evaluations at the end of the first generation of `curve` (generation, evaluations,
/// fitness) whose fitness reaches `target`; None if none does.
pub fn evaluations_to_reach(curve: &[(u32, u64, f64)], target: f64) -> Option<u64> {
    curve
        .iter()
        .find(|&&(_, _, fitness)| fitness >= target)
        .map(|&(_, evaluations, _)| evaluations)
}

/// Distribution summary of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Summary {
    /// Sample size.
    pub count: usize,
    /// Largest value.
    pub max: f64,
    /// Smallest value.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1); 0 for one value.
    pub sd: f64,
    /// First quartile.
    pub q1: f64,
    /// Third quartile.
    pub q3: f64,
    /// Interquartile range q3 − q1.
    pub iqr: f64,
}

/// Summarise a non-empty sample.
pub fn summary(values: &[f64]) -> Option<Summary> {
    let count = values.len();
    if count == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / count as f64;
    let sd = if count > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (count - 1) as f64).sqrt()
    } else {
        0.0
    };
    let q1 = quantile(values, 0.25)?;
    let q3 = quantile(values, 0.75)?;
    Some(Summary {
        count,
        max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        min: values.iter().copied().fold(f64::INFINITY, f64::min),
        median: quantile(values, 0.5)?,
        mean,
        sd,
        q1,
        q3,
        iqr: q3 - q1,
    })
}

/// Result of a two-sided Mann–Whitney U test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, utoipa::ToSchema)]
pub struct MannWhitney {
    /// U statistic of the first sample (number of pairs where it is larger, ties ½).
    pub u: f64,
    /// Normal approximation z, with tie and continuity correction.
    pub z: f64,
    /// Two-sided p-value of the normal approximation.
    pub p_value: f64,
}

/// Two-sided Mann–Whitney U test of `a` against `b` (normal approximation with tie
/// correction and continuity correction). None when either sample is empty.
pub fn mann_whitney(a: &[f64], b: &[f64]) -> Option<MannWhitney> {
    let (n1, n2) = (a.len(), b.len());
    if n1 == 0 || n2 == 0 {
        return None;
    }
    let mut all: Vec<(f64, usize)> = a
        .iter()
        .map(|&v| (v, 0))
        .chain(b.iter().map(|&v| (v, 1)))
        .collect();
    all.sort_by(|x, y| x.0.total_cmp(&y.0));
    // Average ranks over ties; collect Σ(t³ − t) for the variance correction.
    let mut rank_sum_a = 0.0;
    let mut tie_term = 0.0;
    let mut i = 0;
    while i < all.len() {
        let mut j = i;
        while j + 1 < all.len() && all[j + 1].0 == all[i].0 {
            j += 1;
        }
        let average_rank = (i + j) as f64 / 2.0 + 1.0;
        let ties = (j - i + 1) as f64;
        tie_term += ties.powi(3) - ties;
        rank_sum_a += all[i..=j].iter().filter(|x| x.1 == 0).count() as f64 * average_rank;
        i = j + 1;
    }
    let (n1f, n2f) = (n1 as f64, n2 as f64);
    let n = n1f + n2f;
    let u = rank_sum_a - n1f * (n1f + 1.0) / 2.0;
    let mean_u = n1f * n2f / 2.0;
    let variance = n1f * n2f / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)).max(1.0));
    if variance <= 0.0 {
        // Every value tied: no evidence of a difference.
        return Some(MannWhitney {
            u,
            z: 0.0,
            p_value: 1.0,
        });
    }
    let deviation = u - mean_u;
    let corrected = (deviation.abs() - 0.5).max(0.0) * deviation.signum();
    let z = corrected / variance.sqrt();
    let p_value = libm::erfc(z.abs() / std::f64::consts::SQRT_2).min(1.0);
    Some(MannWhitney { u, z, p_value })
}
