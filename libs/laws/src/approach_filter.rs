//! The tuned step 3's distance filter: the distance to the goal and the scene's
//! inverse depth, estimated from the measured `D` and the commanded speed.

use serde::{Deserialize, Serialize};

/// A Kalman filter on the distance to the goal along the desired axis, `y`, metres
/// (positive ahead of the goal, towards the scene), from the measured
/// [`crate::shaped_laws::depth_ratio`] `r = w y` (exact for a scene at one depth `1/w`)
/// and the commanded speed (`y' = v`: step 3 translates along the axis).
///
/// The state is `(c, w)`: `c = w y`, the ratio the robot should measure where it is
/// now, and `w`. Both the prediction (`c' = w v`, with `v` known) and the measurement
/// (`r = c`) are linear in it, so this is a linear Kalman filter with a time-varying
/// transition; `y = c / w`. Two other forms failed here:
/// - on `(y, w)` the measurement `r = y w` is nonlinear, and the linearised filter,
///   started 1.75 m off (the `d_hat` bias from `(-2.3, 4.1)`), settled on a wrong pair
///   and held the robot 1.06 m from the goal;
/// - on `(w y_0, w)`, the ratio at the start and the inverse depth, a random walk of
///   `w` moved the predicted ratio where the robot stands by the travel times the
///   walk: 4.4 m from the start its distance estimate never became better than 2 cm.
///
/// Why a filter: at 0.5 px of noise on ten features 15-19 m out, one frame's `r`
/// scatters by about 0.005, 8 cm of distance. A law fast enough to finish in seconds
/// follows that noise (measured: the robot wandering +-3 cm about the goal with a
/// 0.1 s low-pass); the paper's `g_t = 1000` is slow enough to average it, and takes
/// 39 s. The motion between frames is known (the controller commands it), so the
/// filter averages every frame of the approach instead of only those near the goal,
/// and learns the depth that converts `r` into metres from how `r` changes as the
/// robot moves. It starts from step 2's `d_hat`, which Remark 4(3) leaves biased by
/// `d_hat0 - d0` (37% from `(1, 1)` with the paper's `d_hat0 = 3 m`): the initial
/// uncertainty of `w` says so, and the motion corrects it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApproachFilter {
    /// `c = w y`, the ratio expected where the robot is.
    c: f64,
    /// `w`, 1/m, the inverse depth.
    w_per_m: f64,
    /// Covariance of `(c, w)`.
    p: [[f64; 2]; 2],
    /// Running mean of the squared innovation: the measured noise.
    innovation_sq: f64,
    /// Frames taken so far.
    frames: u32,
    noise: ApproachNoise,
}

/// Frames over which the innovation's mean square is averaged.
const NOISE_FRAMES: f64 = 60.0;

/// The measured noise variance is capped at this multiple of the configured one: a
/// model error (a lateral offset, several depths) must not grow it until the filter
/// stops listening.
const MAX_NOISE_RATIO: f64 = 4.0;

/// The filter's noise model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ApproachNoise {
    /// Standard deviation of one frame's depth ratio before any is measured. Default
    /// 0.005 (0.5 px on the default scene). The filter then measures it: the
    /// innovations' mean square over the last 20 frames, less what the estimate's own
    /// uncertainty explains, between `min_ratio_std` and twice this value
    /// ([`MAX_NOISE_RATIO`] in variance).
    pub ratio_std: f64,
    /// The measured standard deviation is never taken below this. Default 1e-4.
    pub min_ratio_std: f64,
    /// Random error of the commanded speed as the robot's true speed, per unit of
    /// `|v|`, 1/sqrt(s) as a random walk. Default 0.01. A systematic error of the speed
    /// is not noise: `w` absorbs it (`r` changes by `w k` per commanded metre), and
    /// `y` is still zero where `r` is.
    pub speed_error: f64,
    /// Relative standard deviation of the initial distance (`d_hat`). Default 0.5.
    pub initial_distance_rel_std: f64,
    /// Relative random walk of the inverse depth per metre travelled, as a scene of
    /// several depths changes its effective depth with the distance. Default 0.05.
    pub depth_walk_per_m: f64,
}

impl Default for ApproachNoise {
    fn default() -> Self {
        Self {
            ratio_std: 0.005,
            min_ratio_std: 1e-4,
            speed_error: 0.01,
            initial_distance_rel_std: 0.5,
            depth_walk_per_m: 0.05,
        }
    }
}

impl ApproachFilter {
    /// A filter at the start of step 3: the distance `d_hat_m` and the ratio `ratio`
    /// measured there. `None` if either is not usable (non-finite, or `d_hat` not
    /// positive).
    pub fn start(d_hat_m: f64, ratio: f64, noise: ApproachNoise) -> Option<Self> {
        if !(d_hat_m > 0.0 && ratio.is_finite()) {
            return None;
        }
        // A start at the goal gives a ratio near zero and no depth: take the scene to
        // lie at most 100 times as far as d_hat.
        let w = ratio.abs().max(0.01) / d_hat_m;
        let sw = noise.initial_distance_rel_std * w;
        Some(Self {
            c: ratio,
            w_per_m: w,
            p: [[noise.ratio_std.powi(2), 0.0], [0.0, sw * sw]],
            innovation_sq: noise.ratio_std.powi(2),
            frames: 0,
            noise,
        })
    }

    /// A filter that starts from a known distance `y_m` (signed: negative behind the
    /// goal) and inverse depth `w_per_m`, each with the relative standard deviation
    /// `noise.initial_distance_rel_std`. `None` if either is not usable.
    pub fn start_at(y_m: f64, w_per_m: f64, noise: ApproachNoise) -> Option<Self> {
        if !(y_m.is_finite() && w_per_m > 0.0 && w_per_m.is_finite()) {
            return None;
        }
        let sw = noise.initial_distance_rel_std * w_per_m;
        let sc = (noise.initial_distance_rel_std * w_per_m * y_m).hypot(noise.ratio_std);
        Some(Self {
            c: w_per_m * y_m,
            w_per_m,
            p: [[sc * sc, 0.0], [0.0, sw * sw]],
            innovation_sq: noise.ratio_std.powi(2),
            frames: 0,
            noise,
        })
    }

    /// The distance estimate, metres.
    pub fn distance_m(&self) -> f64 {
        self.c / self.w_per_m
    }

    /// The standard deviation of the distance estimate, metres (first order), taken
    /// with the inverse depth two of its deviations low (at most half the estimate):
    /// near the goal `c ~ 0`, and the first-order term in `w`'s error vanishes, while
    /// an overestimated `w` still shrinks `sigma_c / w`. Measured: started near the goal
    /// with `w` from a noisy fit, the filter declared 5 mm where the robot stood 8 cm
    /// off.
    pub fn distance_std_m(&self) -> f64 {
        let w_low = (self.w_per_m - self.p[1][1].max(0.0).sqrt()).max(0.5 * self.w_per_m);
        // y = c / w: gradient (1 / w, -c / w^2).
        let g = [1.0 / w_low, -self.c / (w_low * w_low)];
        let var = g[0] * (self.p[0][0] * g[0] + self.p[0][1] * g[1])
            + g[1] * (self.p[1][0] * g[0] + self.p[1][1] * g[1]);
        var.max(0.0).sqrt()
    }

    /// The scene's depth as estimated, metres.
    pub fn depth_m(&self) -> f64 {
        1.0 / self.w_per_m
    }

    /// Moves the estimate by the commanded speed over `dt_s`: `c += w v dt`, with the
    /// transition `[[1, v dt], [0, 1]]` on the covariance.
    pub fn predict(&mut self, v_m_s: f64, dt_s: f64) {
        let step = v_m_s * dt_s;
        self.c += self.w_per_m * step;
        let p = self.p;
        let p00 = p[0][0] + 2.0 * step * p[0][1] + step * step * p[1][1];
        let p01 = p[0][1] + step * p[1][1];
        let n = &self.noise;
        self.p = [
            [
                p00 + (n.speed_error * v_m_s * self.w_per_m).powi(2) * dt_s,
                p01,
            ],
            [
                p01,
                p[1][1] + (n.depth_walk_per_m * self.w_per_m).powi(2) * step.abs(),
            ],
        ];
    }

    /// Corrects the estimate with one frame's measured depth ratio. A non-finite
    /// ratio is ignored.
    pub fn update(&mut self, ratio: f64) {
        if !ratio.is_finite() {
            return;
        }
        // H = [1, 0].
        let ph = [self.p[0][0], self.p[1][0]];
        let explained = ph[0];
        let innovation = ratio - self.c;
        let r = (self.innovation_sq - explained).clamp(
            self.noise.min_ratio_std.powi(2),
            MAX_NOISE_RATIO * self.noise.ratio_std.powi(2),
        );
        // A plain mean over the first frames, then the running mean: the configured
        // value is only the guess for the first frame (exact features are trusted
        // within a few frames, not after the running mean has forgotten the guess).
        self.frames = self.frames.saturating_add(1);
        let weight = (1.0 / f64::from(self.frames)).max(1.0 / NOISE_FRAMES);
        self.innovation_sq += (innovation * innovation - self.innovation_sq) * weight;
        let s = explained + r;
        let k = [ph[0] / s, ph[1] / s];
        self.c += k[0] * innovation;
        // The inverse depth stays positive: the features grow as the robot nears the
        // scene.
        self.w_per_m = (self.w_per_m + k[1] * innovation).max(1e-4);
        let p = self.p;
        for i in 0..2 {
            for j in 0..2 {
                self.p[i][j] = p[i][j] - k[i] * ph[j];
            }
        }
        let off = 0.5 * (self.p[0][1] + self.p[1][0]);
        self.p[0][1] = off;
        self.p[1][0] = off;
        self.p[0][0] = self.p[0][0].max(1e-14);
        self.p[1][1] = self.p[1][1].max(1e-14);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Backing 4 m to the goal with a scene 17 m out, 0.005 of ratio noise per frame,
    /// and a start estimate 40% too far, then four seconds at rest: over 20 noise seeds the
    /// estimate ends within 3.5 of its own (conservative) standard deviations of the
    /// truth, that deviation is below 1.5 cm, and the depth is learnt within 10%.
    #[test]
    fn the_filter_averages_the_approach_and_learns_the_depth() {
        let z = 17.0;
        let noise = Normal::new(0.0, 0.005).unwrap();
        let mut within = 0;
        for seed in 0..20 {
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            let mut y: f64 = 4.0;
            let mut f = ApproachFilter::start(
                1.4 * y,
                y / z + noise.sample(&mut rng),
                ApproachNoise::default(),
            )
            .unwrap();
            let dt = 1.0 / 30.0;
            while y > 0.0 {
                let v = -(0.8f64.min(1.5 * y.max(0.05)));
                y += v * dt;
                f.predict(v, dt);
                f.update(y / z + noise.sample(&mut rng));
            }
            for _ in 0..120 {
                f.predict(0.0, dt);
                f.update(y / z + noise.sample(&mut rng));
            }
            let (err, std) = (f.distance_m() - y, f.distance_std_m());
            assert!(std < 0.015, "seed {seed}: std {std}");
            assert!(
                (f.depth_m() - z).abs() < 0.1 * z,
                "seed {seed}: depth {}",
                f.depth_m()
            );
            within += usize::from(err.abs() < 3.5 * std);
        }
        assert!(
            within >= 19,
            "{within} of 20 within 3.5 standard deviations"
        );
    }

    #[test]
    fn unusable_starts_are_refused() {
        assert!(ApproachFilter::start(0.0, 0.1, ApproachNoise::default()).is_none());
        assert!(ApproachFilter::start(3.0, f64::NAN, ApproachNoise::default()).is_none());
    }
}
