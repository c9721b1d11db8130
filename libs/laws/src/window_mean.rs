//! The mean of a signal over the last `T` seconds: the handover filter of the tuned laws.

use std::collections::VecDeque;

/// Time-weighted mean over a sliding window of `window_s` seconds.
///
/// The handovers between phases test a noisy measurement against a tolerance. The
/// first-order low-pass that the paper-gains configuration uses has an infinite
/// memory: after the signal reaches zero, its output decays as `exp(-t / tau)`, so a
/// 0.035 m start takes `tau ln(0.035 / 2e-5) = 3.7 s` (with `tau = 0.5 s`) to fall
/// inside a 2e-5 m tolerance. A window forgets its past after `window_s`, whatever the
/// start, and averages the noise as well: `window_s` of 30 Hz frames divides the noise's
/// standard deviation by `sqrt(30 window_s)`.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowMean {
    window_s: f64,
    samples: VecDeque<(f64, f64)>,
    span_s: f64,
    weighted_sum: f64,
}

impl WindowMean {
    /// An empty window of `window_s` seconds.
    pub fn new(window_s: f64) -> Self {
        Self {
            window_s,
            samples: VecDeque::new(),
            span_s: 0.0,
            weighted_sum: 0.0,
        }
    }

    /// The window's length, seconds.
    pub fn window_s(&self) -> f64 {
        self.window_s
    }

    /// Forgets every sample.
    pub fn clear(&mut self) {
        self.samples.clear();
        self.span_s = 0.0;
        self.weighted_sum = 0.0;
    }

    /// Adds `x`, held for `dt_s`, and returns the mean once the window is full
    /// (`None` before).
    pub fn push(&mut self, x: f64, dt_s: f64) -> Option<f64> {
        self.samples.push_back((dt_s, x));
        self.span_s += dt_s;
        self.weighted_sum += dt_s * x;
        while let Some(&(dt, v)) = self.samples.front() {
            if self.span_s - dt < self.window_s {
                break;
            }
            self.samples.pop_front();
            self.span_s -= dt;
            self.weighted_sum -= dt * v;
        }
        // Sums of many small terms drift; recompute when the window has turned over.
        if self.samples.len() == 1 {
            self.weighted_sum = dt_s * x;
        }
        (self.span_s >= self.window_s * (1.0 - 1e-9)).then(|| self.weighted_sum / self.span_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn the_mean_covers_the_window_and_forgets_what_is_older() {
        let mut w = WindowMean::new(0.1);
        for _ in 0..19 {
            assert!(w.push(5.0, 0.005).is_none());
        }
        assert_relative_eq!(w.push(5.0, 0.005).unwrap(), 5.0, epsilon = 1e-9);
        for _ in 0..20 {
            w.push(1.0, 0.005);
        }
        assert_relative_eq!(w.push(1.0, 0.005).unwrap(), 1.0, epsilon = 1e-9);
        w.clear();
        assert!(w.push(1.0, 0.005).is_none());
    }
}
