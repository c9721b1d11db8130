//! Neighbourhood support of feature matches: a match is kept when enough of its
//! nearest neighbours in the desired image move with it to the current image.
//!
//! Why: on a repeated pattern (a checkerboard, tiles, a row of windows) the
//! descriptor of one cell matches the next cell's almost as well, and a mismatch by
//! one period survives the ratio test. Displaced along an epipolar line, such a
//! mismatch fits a fundamental matrix as well as a real point off the pattern's plane
//! does, and enough of them pick a wrong `F` (measured on the stereo-chessboard
//! pairs, `docs/RESULTS.md`). A correct match moves like the scene points next to it,
//! which lie on the same surface or near it; a mismatch by one period moves a whole
//! period away from its neighbours. This is the motion-smoothness prior of grid-based
//! motion statistics (Bian et al., GMS, CVPR 2017), per match with its `k` nearest
//! neighbours rather than on a grid.

use nalgebra::Point2;

/// The filter's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeighbourSupport {
    /// Neighbours examined per match (nearest in the desired image). Default 8.
    pub neighbours: usize,
    /// Neighbours that must agree. Default 2: a correct match at a depth edge still
    /// has neighbours on its own side.
    pub min_agreeing: usize,
    /// Two displacements agree when they differ by at most
    /// `tolerance_px + slope * distance`, with `distance` between the two desired
    /// points: depth, and so the displacement, changes along a surface. Default 3 px.
    pub tolerance_px: f64,
    /// Default 0.25 (px of displacement per px of separation).
    pub slope: f64,
}

impl Default for NeighbourSupport {
    fn default() -> Self {
        Self {
            neighbours: 8,
            min_agreeing: 2,
            tolerance_px: 3.0,
            slope: 0.25,
        }
    }
}

impl NeighbourSupport {
    /// Which matches `(desired[i], current[i])` their neighbours support. With fewer
    /// than `min_agreeing + 1` matches, none can be supported.
    pub fn supported(&self, desired: &[Point2<f64>], current: &[Point2<f64>]) -> Vec<bool> {
        let n = desired.len().min(current.len());
        let moves: Vec<_> = (0..n).map(|i| current[i] - desired[i]).collect();
        let mut nearest: Vec<(f64, usize)> = Vec::with_capacity(n);
        (0..n)
            .map(|i| {
                nearest.clear();
                nearest.extend(
                    (0..n)
                        .filter(|&j| j != i)
                        .map(|j| ((desired[j] - desired[i]).norm_squared(), j)),
                );
                let k = self.neighbours.min(nearest.len());
                if k == 0 {
                    return false;
                }
                nearest.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
                let agreeing = nearest[..k]
                    .iter()
                    .filter(|(d2, j)| {
                        (moves[*j] - moves[i]).norm() <= self.tolerance_px + self.slope * d2.sqrt()
                    })
                    .count();
                agreeing >= self.min_agreeing
            })
            .collect()
    }

    /// Keeps the supported matches, in order.
    pub fn filter(&self, desired: &mut Vec<Point2<f64>>, current: &mut Vec<Point2<f64>>) {
        let keep = self.supported(desired, current);
        let mut flags = keep.iter();
        desired.retain(|_| *flags.next().unwrap_or(&false));
        let mut flags = keep.iter();
        current.retain(|_| *flags.next().unwrap_or(&false));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10x10 lattice of points moved by a smooth field (a little rotation and
    /// scale), with three matches moved by one lattice period instead and one moved
    /// at random: the smooth ones are kept, the others dropped.
    #[test]
    fn matches_off_by_one_period_are_dropped_and_smooth_ones_kept() {
        let pitch = 30.0;
        let (mut d, mut c) = (vec![], vec![]);
        for i in 0..10 {
            for j in 0..10 {
                let p = Point2::new(100.0 + pitch * f64::from(i), 80.0 + pitch * f64::from(j));
                let q = Point2::new(
                    1.02 * p.x - 0.03 * p.y + 12.0,
                    0.03 * p.x + 1.02 * p.y - 5.0,
                );
                d.push(p);
                c.push(q);
            }
        }
        let wrong = [11usize, 45, 78];
        for &w in &wrong {
            c[w].x += pitch;
        }
        c[60] = Point2::new(3.0, 400.0);
        let keep = NeighbourSupport::default().supported(&d, &c);
        for (i, k) in keep.iter().enumerate() {
            let bad = wrong.contains(&i) || i == 60;
            assert_eq!(*k, !bad, "match {i}");
        }
        let (mut d2, mut c2) = (d.clone(), c.clone());
        NeighbourSupport::default().filter(&mut d2, &mut c2);
        assert_eq!((d2.len(), c2.len()), (96, 96));
        assert!(!c2.contains(&c[60]));
    }

    #[test]
    fn too_few_matches_are_not_supported() {
        let d = [Point2::new(0.0, 0.0), Point2::new(5.0, 0.0)];
        let keep = NeighbourSupport::default().supported(&d, &d);
        assert_eq!(keep, vec![false, false]);
        assert!(NeighbourSupport::default().supported(&[], &[]).is_empty());
    }
}
