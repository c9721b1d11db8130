//! Least-squares null vectors of stacked linear constraints.

use nalgebra::{SMatrix, SVector};

/// The unit vector `x` minimising `|A x|` for the 9-column rows given, with the
/// eigenvalues of `A^T A` in increasing order (the squared singular values).
///
/// Solved on the normal equations with a fixed-size symmetric eigen-decomposition, as
/// OpenCV's 8-point does: on normalised coordinates this is as accurate as an SVD of
/// `A` and several times faster for the tens of points a frame has.
pub fn null_vector_9(rows: impl Iterator<Item = [f64; 9]>) -> Option<(SVector<f64, 9>, [f64; 9])> {
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    let mut n = 0usize;
    for r in rows {
        let v = SVector::<f64, 9>::from_row_slice(&r);
        ata += v * v.transpose();
        n += 1;
    }
    if n < 8 || !ata.iter().all(|x| x.is_finite()) {
        return None;
    }
    let eig = nalgebra::SymmetricEigen::new(ata);
    let mut order: Vec<usize> = (0..9).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let x = eig.eigenvectors.column(order[0]).into_owned();
    let mut values = [0.0; 9];
    for (k, &i) in order.iter().enumerate() {
        values[k] = eig.eigenvalues[i].max(0.0);
    }
    Some((x, values))
}

/// Singular values, largest first, of an `n x 9` design matrix (dynamic size: faer).
pub fn singular_values_9(rows: &[[f64; 9]]) -> Option<Vec<f64>> {
    if rows.is_empty() {
        return None;
    }
    let a = faer::Mat::<f64>::from_fn(rows.len(), 9, |i, j| rows[i][j]);
    let svd = a.thin_svd().ok()?;
    let s = svd.S().column_vector();
    Some((0..s.nrows()).map(|i| s[i]).collect())
}
