//! Robust estimation over a minimal solver: RANSAC with an adaptive iteration count,
//! and least median of squares (LMedS).

use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A model that can be fitted from a minimal sample and scored per correspondence.
pub trait Solver {
    /// The model.
    type Model: Copy;
    /// Correspondences in a minimal sample.
    const SAMPLE: usize;
    /// Number of correspondences.
    fn count(&self) -> usize;
    /// Fits from the correspondences at `idx` (minimal or more); `None` if degenerate.
    fn fit(&self, idx: &[usize]) -> Option<Self::Model>;
    /// Squared residual of correspondence `i`, px^2.
    fn residual_sq(&self, model: &Self::Model, i: usize) -> f64;
}

/// Matched points `(image 1, image 2)`, pixels, in the same order.
pub type Correspondences = (Vec<nalgebra::Point2<f64>>, Vec<nalgebra::Point2<f64>>);

/// The correspondences at `idx`, from both images: what a solver fits a sample on.
pub fn gather(
    x1: &[nalgebra::Point2<f64>],
    x2: &[nalgebra::Point2<f64>],
    idx: &[usize],
) -> Correspondences {
    (
        idx.iter().map(|&i| x1[i]).collect(),
        idx.iter().map(|&i| x2[i]).collect(),
    )
}

/// The correspondences flagged in `flags` (a fit's inliers), in order.
pub fn inliers_of(
    x1: &[nalgebra::Point2<f64>],
    x2: &[nalgebra::Point2<f64>],
    flags: &[bool],
) -> Correspondences {
    x1.iter()
        .zip(x2)
        .zip(flags)
        .filter(|(_, &k)| k)
        .map(|((a, b), _)| (*a, *b))
        .unzip()
}

/// Torr's GRIC of a model of dimension `d` with `k` parameters in the 4-dimensional
/// joint image space of two views, from the squared distances `e_sq` (px^2) of the
/// `n` correspondences to the model's variety: `sum min(e^2 / sigma^2, 2 (4 - d)) +
/// d n ln 4 + k ln(4 n)`. Lower is better. `F` has `d = 3`, `k = 7`; a homography
/// `d = 2`, `k = 8`; a pure rotation `d = 2`, `k = 3`.
pub fn gric(e_sq: impl Iterator<Item = f64>, sigma_px: f64, n: usize, d: usize, k: usize) -> f64 {
    let cap = 2.0 * (4 - d) as f64;
    let fit: f64 = e_sq.map(|e| (e / (sigma_px * sigma_px)).min(cap)).sum();
    fit + (d * n) as f64 * 4f64.ln() + k as f64 * (4.0 * n as f64).ln()
}

/// Which robust method, with its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// RANSAC (MSAC scoring): keep the sample with the least truncated squared
    /// residual, truncated at `threshold_px`; stop when `confidence` that an
    /// outlier-free sample was drawn is reached.
    Ransac {
        /// Inlier threshold on the residual, pixels.
        threshold_px: f64,
        /// Probability that an all-inlier sample was drawn, e.g. 0.999.
        confidence: f64,
        /// Upper bound on the iterations.
        max_iterations: usize,
    },
    /// LMedS: keep the sample with the least median residual; inliers are within
    /// 2.5 robust standard deviations. Breaks down beyond 50% outliers.
    Lmeds {
        /// Iterations; enough for a 50% outlier rate at 0.99 confidence by default.
        iterations: usize,
    },
}

/// A robust fit.
#[derive(Debug, Clone)]
pub struct Robust<M> {
    /// The model refitted on all inliers.
    pub model: M,
    /// Inlier flag per correspondence.
    pub inliers: Vec<bool>,
    /// Number of inliers.
    pub inlier_count: usize,
    /// RMS residual over the inliers, pixels.
    pub rms_px: f64,
    /// Iterations run.
    pub iterations: usize,
}

/// RANSAC iterations needed for `confidence` at inlier ratio `w` with samples of `m`.
pub fn adaptive_iterations(confidence: f64, w: f64, m: usize, max: usize) -> usize {
    let p_good = w.powi(m as i32);
    if p_good <= 0.0 {
        return max;
    }
    if p_good >= 1.0 {
        return 1;
    }
    let n = (1.0 - confidence).ln() / (1.0 - p_good).ln();
    if n.is_finite() {
        (n.ceil() as usize).clamp(1, max)
    } else {
        max
    }
}

/// Runs `method` on `solver`, seeded for reproducibility. `None` if fewer
/// correspondences than a minimal sample, or if no sample gave a model.
pub fn estimate<S: Solver>(solver: &S, method: Method, seed: u64) -> Option<Robust<S::Model>> {
    let n = solver.count();
    if n < S::SAMPLE {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut residuals = vec![0.0; n];
    let mut scratch = vec![0.0; n];
    let mut idx = vec![0usize; S::SAMPLE];
    let mut best: Option<(S::Model, f64)> = None; // model, score (lower is better)
    let mut iterations = 0;
    let mut limit = match method {
        Method::Ransac { max_iterations, .. } => max_iterations,
        Method::Lmeds { iterations } => iterations,
    };
    while iterations < limit {
        iterations += 1;
        for (slot, i) in idx.iter_mut().zip(sample(&mut rng, n, S::SAMPLE)) {
            *slot = i;
        }
        let Some(model) = solver.fit(&idx) else {
            continue;
        };
        for (i, r) in residuals.iter_mut().enumerate() {
            *r = solver.residual_sq(&model, i);
        }
        let mut inlier_count = 0usize;
        let score = match method {
            // MSAC (Torr and Zisserman): the truncated quadratic cost, not the inlier
            // count, so that among samples with equal support the tighter fit wins.
            Method::Ransac { threshold_px, .. } => {
                let t2 = threshold_px * threshold_px;
                residuals
                    .iter()
                    .map(|&r| {
                        if r <= t2 {
                            inlier_count += 1;
                            r
                        } else {
                            t2
                        }
                    })
                    .sum::<f64>()
            }
            Method::Lmeds { .. } => {
                scratch.copy_from_slice(&residuals);
                median(&mut scratch)
            }
        };
        if best.as_ref().is_none_or(|(_, s)| score < *s) {
            best = Some((model, score));
            if let Method::Ransac {
                confidence,
                max_iterations,
                ..
            } = method
            {
                limit = limit.min(adaptive_iterations(
                    confidence,
                    inlier_count as f64 / n as f64,
                    S::SAMPLE,
                    max_iterations,
                ));
            }
        }
    }
    let (model, score) = best?;
    let threshold_sq = match method {
        Method::Ransac { threshold_px, .. } => threshold_px * threshold_px,
        Method::Lmeds { .. } => {
            // Rousseeuw's robust standard deviation from the median squared residual.
            let sigma =
                1.4826 * (1.0 + 5.0 / (n - S::SAMPLE).max(1) as f64) * score.max(0.0).sqrt();
            (2.5 * sigma).powi(2).max(1e-12)
        }
    };
    refine(solver, model, threshold_sq, iterations)
}

/// Refits on the inliers of `model` until the inlier set stops changing (at most a few
/// rounds), and reports the final fit.
///
/// The refit threshold is tightened to 2.5 robust standard deviations of the inliers'
/// residuals (floor 0.3 px), as locally optimised RANSAC does: with the sampling
/// threshold alone, maximum consensus let one outlier in whose leverage on the
/// algebraic refit turned the epipole by 16 degrees (seed 3 of the synthetic test).
fn refine<S: Solver>(
    solver: &S,
    sample_model: S::Model,
    threshold_sq: f64,
    iterations: usize,
) -> Option<Robust<S::Model>> {
    let n = solver.count();
    let inliers_of = |m: &S::Model, t: f64| -> Vec<bool> {
        (0..n).map(|i| solver.residual_sq(m, i) <= t).collect()
    };
    let refit = |inl: &[bool]| -> Option<S::Model> {
        let idx: Vec<usize> = (0..n).filter(|&i| inl[i]).collect();
        (idx.len() >= S::SAMPLE).then(|| solver.fit(&idx)).flatten()
    };
    // 1. Refit on the sample's consensus set at the sampling threshold.
    let mut inliers = inliers_of(&sample_model, threshold_sq);
    let mut model = refit(&inliers).unwrap_or(sample_model);
    // 2. Tighten the threshold to 2.5 robust standard deviations of that fit's residuals.
    let mut within: Vec<f64> = (0..n)
        .map(|i| solver.residual_sq(&model, i))
        .filter(|&r| r <= threshold_sq)
        .map(f64::sqrt)
        .collect();
    let tight_sq = if within.len() > S::SAMPLE {
        let sigma = 1.4826 * median(&mut within);
        threshold_sq
            .min((2.5 * sigma).powi(2))
            .max(0.09f64.min(threshold_sq))
    } else {
        threshold_sq
    };
    // 3. Iterate refits at the tightened threshold until the set settles.
    for _ in 0..3 {
        let next = inliers_of(&model, tight_sq);
        if next == inliers {
            break;
        }
        inliers = next;
        match refit(&inliers) {
            Some(m) => model = m,
            None => break,
        }
    }
    inliers = inliers_of(&model, tight_sq);
    let idx: Vec<usize> = (0..n).filter(|&i| inliers[i]).collect();
    let inlier_count = idx.len();
    if inlier_count == 0 {
        return None;
    }
    let rms_px = (idx
        .iter()
        .map(|&i| solver.residual_sq(&model, i))
        .sum::<f64>()
        / inlier_count as f64)
        .sqrt();
    Some(Robust {
        model,
        inliers,
        inlier_count,
        rms_px,
        iterations,
    })
}

fn median(v: &mut [f64]) -> f64 {
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_iterations_match_the_textbook_values() {
        // 8-point samples, 50% inliers, 99% confidence: 1177 iterations.
        assert_eq!(adaptive_iterations(0.99, 0.5, 8, 100_000), 1177);
        assert_eq!(adaptive_iterations(0.99, 1.0, 8, 100), 1);
        assert_eq!(adaptive_iterations(0.99, 0.0, 8, 100), 100);
    }
}
