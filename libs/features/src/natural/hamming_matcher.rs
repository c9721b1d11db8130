//! Brute-force matching of 256-bit binary descriptors (ORB's) with Lowe's ratio test
//! and the mutual-best check, in one sweep over the distance matrix.
//!
//! OpenCV's `BFMatcher::knnMatch` asked twice (forward with k = 2 for the ratio,
//! backward with k = 1 for mutuality) computes every Hamming distance twice and keeps
//! them in `DMatch` vectors; here each distance is computed once, with the CPU's
//! `popcnt` where it has one, and only the two best per row and the best per column are
//! kept. The selection is the same as the two OpenCV calls': the earlier index wins a
//! tie, as in OpenCV's own insertion (`tests/integration/hamming_matcher.rs` compares
//! them on real images).

use opencv::core::{Mat, CV_8U};
use opencv::prelude::*;

/// Bytes of one ORB descriptor.
pub const DESCRIPTOR_BYTES: usize = 32;

/// Descriptors as rows of four 64-bit words.
#[derive(Debug, Clone, Default)]
pub struct BinaryDescriptors(Vec<[u64; 4]>);

impl BinaryDescriptors {
    /// The rows of an 8-bit, one-channel `Mat` of [`DESCRIPTOR_BYTES`] columns, as
    /// OpenCV's ORB writes them; an empty `Mat` gives no descriptors.
    pub fn from_mat(m: &Mat) -> opencv::Result<Self> {
        if m.empty() {
            return Ok(Self::default());
        }
        if m.depth() != CV_8U || m.channels() != 1 || m.cols() as usize != DESCRIPTOR_BYTES {
            return Err(opencv::Error::new(
                opencv::core::StsBadArg,
                format!(
                    "expected {DESCRIPTOR_BYTES}-byte binary descriptors, got {} columns of depth {} and {} channels",
                    m.cols(),
                    m.depth(),
                    m.channels()
                ),
            ));
        }
        let mut rows = Vec::with_capacity(m.rows() as usize);
        for r in 0..m.rows() {
            let bytes = m.at_row::<u8>(r)?;
            let mut words = [0u64; 4];
            for (w, chunk) in words.iter_mut().zip(bytes.chunks_exact(8)) {
                let mut b = [0u8; 8];
                b.copy_from_slice(chunk);
                *w = u64::from_le_bytes(b);
            }
            rows.push(words);
        }
        Ok(Self(rows))
    }

    /// How many descriptors.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// A match kept by [`ratio_mutual_matches`]: indices into the query and the train set
/// and their Hamming distance, bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BinaryMatch {
    /// Index in the query descriptors.
    pub query: usize,
    /// Index in the train descriptors.
    pub train: usize,
    /// Hamming distance, bits (0 to 256).
    pub distance_bits: u32,
}

#[inline(always)]
fn hamming(a: &[u64; 4], b: &[u64; 4]) -> u32 {
    (a[0] ^ b[0]).count_ones()
        + (a[1] ^ b[1]).count_ones()
        + (a[2] ^ b[2]).count_ones()
        + (a[3] ^ b[3]).count_ones()
}

/// The best two per query row `(distance, index)` and the best per train column.
type Sweep = (Vec<[(u32, u32); 2]>, Vec<(u32, u32)>);

#[inline(always)]
fn sweep_generic(query: &[[u64; 4]], train: &[[u64; 4]]) -> Sweep {
    const NONE: (u32, u32) = (u32::MAX, u32::MAX);
    let mut rows = vec![[NONE; 2]; query.len()];
    let mut cols = vec![NONE; train.len()];
    for (i, q) in query.iter().enumerate() {
        let mut best = [NONE; 2];
        for (j, t) in train.iter().enumerate() {
            let d = hamming(q, t);
            if d < best[0].0 {
                best[1] = best[0];
                best[0] = (d, j as u32);
            } else if d < best[1].0 {
                best[1] = (d, j as u32);
            }
            if d < cols[j].0 {
                cols[j] = (d, i as u32);
            }
        }
        rows[i] = best;
    }
    (rows, cols)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "popcnt")]
unsafe fn sweep_popcnt(query: &[[u64; 4]], train: &[[u64; 4]]) -> Sweep {
    sweep_generic(query, train)
}

fn sweep(query: &[[u64; 4]], train: &[[u64; 4]]) -> Sweep {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("popcnt") {
        // SAFETY: the CPU has been checked to have the `popcnt` instruction that the
        // function is compiled with; it has no other requirement.
        return unsafe { sweep_popcnt(query, train) };
    }
    sweep_generic(query, train)
}

/// Each query descriptor's nearest train descriptor, kept when it passes Lowe's ratio
/// test (its distance below `ratio` times the second-nearest's; a query with a single
/// train descriptor has no second and passes) and when the train descriptor's own
/// nearest query is this one. In query order.
pub fn ratio_mutual_matches(
    query: &BinaryDescriptors,
    train: &BinaryDescriptors,
    ratio: f32,
) -> Vec<BinaryMatch> {
    if query.is_empty() || train.is_empty() {
        return vec![];
    }
    let (rows, cols) = sweep(&query.0, &train.0);
    rows.iter()
        .enumerate()
        .filter_map(|(i, [best, second])| {
            let (d, j) = (best.0, best.1 as usize);
            let has_second = second.1 != u32::MAX;
            if has_second && d as f32 >= ratio * second.0 as f32 {
                return None;
            }
            (cols[j].1 as usize == i).then_some(BinaryMatch {
                query: i,
                train: j,
                distance_bits: d,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(rows: &[[u64; 4]]) -> BinaryDescriptors {
        BinaryDescriptors(rows.to_vec())
    }

    #[test]
    fn the_nearest_is_kept_only_when_clearly_nearest_and_mutual() {
        let low = |n: u32| (1u64 << n) - 1;
        // Query 0 is 1 bit from train 0 and 21 from train 1: kept. Query 1 is 5 bits
        // from train 1 and 6 from train 2: fails the ratio. Query 2 is nearest to
        // train 0 too (3 bits), but train 0's nearest is query 0: not mutual.
        let train = set(&[[0; 4], [0, low(20), 0, 0], [0, low(21), 0, 0]]);
        let query = set(&[
            [low(1), 0, 0, 0],
            [0, low(20) ^ low(5), 0, 0],
            [low(3), 0, 0, 0],
        ]);
        let m = ratio_mutual_matches(&query, &train, 0.8);
        assert_eq!(
            m,
            vec![BinaryMatch {
                query: 0,
                train: 0,
                distance_bits: 1
            }]
        );
        assert!(ratio_mutual_matches(&query, &BinaryDescriptors::default(), 0.8).is_empty());
    }

    #[test]
    fn the_popcount_sweep_equals_the_portable_one() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let q: Vec<[u64; 4]> = (0..50).map(|_| [next(), next(), next(), next()]).collect();
        let t: Vec<[u64; 4]> = (0..70).map(|_| [next(), next(), next(), next()]).collect();
        assert_eq!(sweep(&q, &t), sweep_generic(&q, &t));
    }

    #[test]
    fn a_mat_of_the_wrong_shape_is_refused_with_its_shape() {
        let m =
            Mat::new_rows_cols_with_default(3, 16, CV_8U, opencv::core::Scalar::all(0.0)).unwrap();
        let e = BinaryDescriptors::from_mat(&m).unwrap_err().to_string();
        assert!(e.contains("16 columns"), "{e}");
    }
}
