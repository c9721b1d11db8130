//! A natural scene as the target: ORB features of the current image matched against
//! the desired image's, with Lowe's ratio test and a mutual-best check
//! ([`crate::natural::hamming_matcher`]); the robust
//! estimators then reject the remaining outliers. Matches that their neighbours do not
//! move with are dropped ([`crate::natural::neighbour_support`]), and each one left is refined
//! to a fraction of a pixel ([`crate::natural::subpixel_match`]).

use crate::natural::hamming_matcher::{ratio_mutual_matches, BinaryDescriptors};
use crate::natural::neighbour_support::NeighbourSupport;
use crate::natural::subpixel_match::{refine_matches, SubpixelConfig};
use nalgebra::Point2;
use opencv::core::{KeyPoint, Mat, Ptr, Vector};
use opencv::features2d::ORB;
use opencv::prelude::*;

/// Matches frames against one desired image.
pub struct OrbMatcher {
    orb: Ptr<ORB>,
    desired_keypoints: Vector<KeyPoint>,
    desired_descriptors: BinaryDescriptors,
    desired_image: Mat,
    /// The neighbourhood-support filter; `None` keeps every match that passes the
    /// ratio and mutual-best tests.
    pub neighbour_support: Option<NeighbourSupport>,
    /// The sub-pixel refinement of every match; `None` keeps ORB's keypoints.
    pub subpixel: Option<SubpixelConfig>,
    /// Lowe's ratio: a match is kept when its distance is below this fraction of the
    /// second-best. Default 0.8.
    pub ratio: f32,
}

impl OrbMatcher {
    /// Extracts up to `features` ORB features from the desired image.
    pub fn new(desired: &Mat, features: i32) -> opencv::Result<Self> {
        let mut orb = ORB::create(
            features,
            1.2,
            8,
            31,
            0,
            2,
            opencv::features2d::ORB_ScoreType::HARRIS_SCORE,
            31,
            20,
        )?;
        let mut desired_keypoints = Vector::new();
        let mut desired_descriptors = Mat::default();
        orb.detect_and_compute(
            desired,
            &Mat::default(),
            &mut desired_keypoints,
            &mut desired_descriptors,
            false,
        )?;
        Ok(Self {
            orb,
            desired_keypoints,
            desired_descriptors: BinaryDescriptors::from_mat(&desired_descriptors)?,
            desired_image: desired.try_clone()?,
            neighbour_support: Some(NeighbourSupport::default()),
            subpixel: Some(SubpixelConfig::default()),
            ratio: 0.8,
        })
    }

    /// Features of the desired image.
    pub fn desired_features(&self) -> usize {
        self.desired_keypoints.len()
    }

    /// The matches of `image` against the desired image's features that pass the
    /// ratio and mutual-best tests.
    pub fn putative(&mut self, image: &Mat) -> opencv::Result<PutativeMatches> {
        let mut kp = Vector::<KeyPoint>::new();
        let mut desc = Mat::default();
        self.orb
            .detect_and_compute(image, &Mat::default(), &mut kp, &mut desc, false)?;
        if kp.is_empty() || self.desired_keypoints.is_empty() {
            return Ok(PutativeMatches(vec![]));
        }
        let current = BinaryDescriptors::from_mat(&desc)?;
        let mut pairs = vec![];
        for m in ratio_mutual_matches(&current, &self.desired_descriptors, self.ratio) {
            if let (Ok(kd), Ok(kc)) = (self.desired_keypoints.get(m.train), kp.get(m.query)) {
                pairs.push((kd, kc));
            }
        }
        Ok(PutativeMatches(pairs))
    }

    /// Putative correspondences `(desired, current)` in pixels, those without
    /// neighbourhood support dropped, the current points refined to sub-pixel where
    /// their patch locks on.
    pub fn matches(
        &mut self,
        image: &Mat,
    ) -> opencv::Result<vs_estimators::robust::Correspondences> {
        let putative = self.putative(image)?;
        Ok(self.refined(image, &putative))
    }

    /// [`Self::matches`] from matches already found in `image` by [`Self::putative`].
    pub fn refined(
        &self,
        image: &Mat,
        putative: &PutativeMatches,
    ) -> vs_estimators::robust::Correspondences {
        let point = |k: &KeyPoint| Point2::new(f64::from(k.pt().x), f64::from(k.pt().y));
        let (mut d, mut c): (Vec<_>, Vec<_>) = putative
            .0
            .iter()
            .map(|(kd, kc)| (point(kd), point(kc)))
            .unzip();
        if let Some(support) = &self.neighbour_support {
            support.filter(&mut d, &mut c);
        }
        if let Some(cfg) = &self.subpixel {
            refine_matches(&self.desired_image, image, &d, &mut c, cfg);
        }
        (d, c)
    }
}

/// ORB matches that passed the ratio and mutual-best tests, as `(desired, current)`
/// keypoints ([`OrbMatcher::putative`]).
pub struct PutativeMatches(Vec<(KeyPoint, KeyPoint)>);

impl PutativeMatches {
    /// How the current image is turned and scaled against the desired one: the turn
    /// about the optical axis, radians (positive from +x towards +y), is the circular
    /// median of ORB's keypoint orientation in the current image less that in the
    /// desired one. One orientation (intensity centroid of a 31-px patch) is good to
    /// several degrees, the median of hundreds to a degree or two; wrong matches turn
    /// at random and move a median little. `None` with fewer than
    /// [`MIN_MATCHES_FOR_TURN`], or when the turns do not agree ([`common_turn_of`]).
    /// The scale is the median ratio of the keypoints' sizes, a power of the
    /// pyramid's 1.2.
    pub fn common_motion(&self) -> Option<CommonMotion> {
        let turns: Vec<f64> = self
            .0
            .iter()
            .map(|(d, c)| f64::from(c.angle() - d.angle()).to_radians())
            .collect();
        let turn_rad = common_turn_of(&turns)?;
        let mut log_scales: Vec<f64> = self
            .0
            .iter()
            .map(|(d, c)| (f64::from(c.size()) / f64::from(d.size()).max(1e-6)).ln())
            .collect();
        log_scales.sort_by(f64::total_cmp);
        Some(CommonMotion {
            turn_rad,
            scale: log_scales[log_scales.len() / 2].exp(),
        })
    }
}

/// How the current view is turned and scaled against the desired one, by ORB
/// ([`PutativeMatches::common_motion`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommonMotion {
    /// Radians, positive from +x towards +y.
    pub turn_rad: f64,
    /// Sizes in the current view over sizes in the desired one.
    pub scale: f64,
}

/// Putative matches below which [`PutativeMatches::common_motion`] gives none.
pub const MIN_MATCHES_FOR_TURN: usize = 10;

/// Of the turns (radians), at least this share must lie within [`TURN_AGREEMENT_DEG`]
/// of their median for it to be the views' turn: turns at random put 1/12 there, the
/// real pairs of `docs/RESULTS.md` 0.45 to 0.99.
pub const MIN_TURN_AGREEMENT: f64 = 0.25;

/// Degrees either side of the median, for [`MIN_TURN_AGREEMENT`].
pub const TURN_AGREEMENT_DEG: f64 = 15.0;

/// The views' common turn from the matches' turns (radians): their circular median,
/// when there are at least [`MIN_MATCHES_FOR_TURN`] and [`MIN_TURN_AGREEMENT`] of them
/// agree with it.
pub fn common_turn_of(turns: &[f64]) -> Option<f64> {
    if turns.len() < MIN_MATCHES_FOR_TURN {
        return None;
    }
    let median = circular_median_rad(turns);
    let near = turns
        .iter()
        .filter(|t| {
            let d = *t - median;
            d.sin().atan2(d.cos()).abs() <= TURN_AGREEMENT_DEG.to_radians()
        })
        .count();
    (near as f64 >= MIN_TURN_AGREEMENT * turns.len() as f64).then_some(median)
}

/// The median of angles on the circle: about their circular mean, the median of each
/// one's signed difference from it. Radians, in (-pi, pi]. `angles` must not be empty.
fn circular_median_rad(angles: &[f64]) -> f64 {
    use std::f64::consts::{PI, TAU};
    let (sx, sy) = angles
        .iter()
        .fold((0.0, 0.0), |(x, y), a| (x + a.cos(), y + a.sin()));
    let mean = sy.atan2(sx);
    let wrap = |a: f64| PI - (PI - a).rem_euclid(TAU);
    let mut offsets: Vec<f64> = angles.iter().map(|a| wrap(a - mean)).collect();
    offsets.sort_by(f64::total_cmp);
    wrap(mean + offsets[offsets.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_circular_median_holds_across_the_half_turn_and_ignores_outliers() {
        let deg = |d: f64| d.to_radians();
        // Eight turns about 180 deg, on both sides of the cut, and two at random.
        let angles: Vec<f64> = [
            178.0, -179.0, 179.5, -177.0, 176.0, 180.0, -178.5, 179.0, 20.0, -90.0,
        ]
        .map(deg)
        .to_vec();
        let m = circular_median_rad(&angles).to_degrees();
        assert!((m.abs() - 179.5).abs() < 1.01, "{m}");
        let small: Vec<f64> = [-3.0, 1.0, 2.0, 0.5, 60.0].map(deg).to_vec();
        assert!((circular_median_rad(&small).to_degrees() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn turns_spread_round_the_circle_or_too_few_give_no_common_turn() {
        // 36 turns every 10 degrees: 4 of 36 within 15 degrees of any median.
        let spread: Vec<f64> = (0..36).map(|i| f64::from(i * 10).to_radians()).collect();
        assert_eq!(common_turn_of(&spread), None);
        // Ten of them near 90 degrees make a quarter that agree.
        let mut agreeing = spread.clone();
        agreeing.extend((0..10).map(|i| f64::from(85 + i).to_radians()));
        let turn = common_turn_of(&agreeing).expect("a turn").to_degrees();
        assert!((turn - 90.0).abs() < 5.0, "{turn}");
        assert_eq!(common_turn_of(&agreeing[..MIN_MATCHES_FOR_TURN - 1]), None);
    }
}
