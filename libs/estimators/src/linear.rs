//! Least-squares null vectors of stacked linear constraints.

use nalgebra::{SMatrix, SVector};

/// The unit vector `x` minimising `|A x|` for the 9-column rows given, with the
/// eigenvalues of `A^T A` in increasing order (the squared singular values; only the
/// smallest is computed on the fast path, the others are NaN).
///
/// Solved on the normal equations with a fixed-size symmetric eigen-decomposition, as
/// OpenCV's 8-point does: on normalised coordinates this is as accurate as an SVD of
/// `A` and several times faster for the tens of points a frame has.
pub fn null_vector_9(rows: impl Iterator<Item = [f64; 9]>) -> Option<(SVector<f64, 9>, [f64; 9])> {
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    let mut n = 0usize;
    for r in rows {
        // Upper triangle only; mirrored below.
        for i in 0..9 {
            let ri = r[i];
            for j in i..9 {
                ata[(i, j)] += ri * r[j];
            }
        }
        n += 1;
    }
    for i in 0..9 {
        for j in 0..i {
            ata[(i, j)] = ata[(j, i)];
        }
    }
    if n < 8 || !ata.iter().all(|x| x.is_finite()) {
        return None;
    }
    if let Some(x) = inverse_iteration(&ata) {
        let lambda = (ata * x).dot(&x).max(0.0);
        let mut values = [f64::NAN; 9];
        values[0] = lambda;
        return Some((x, values));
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

/// The eigenvector of the smallest eigenvalue of a symmetric positive semi-definite
/// `M` by inverse iteration on its LU factors, when it converges within a few steps
/// (it does at rate `lambda_min / lambda_2`, tiny for a well-posed least-squares
/// problem). `None` (use a full eigen-decomposition) if `M` is singular or the
/// smallest eigenvalue is not well separated.
fn inverse_iteration(m: &SMatrix<f64, 9, 9>) -> Option<SVector<f64, 9>> {
    let lu = m.lu();
    let mut x = SVector::<f64, 9>::from_element(1.0 / 3.0);
    let scale = m.diagonal().sum();
    for _ in 0..4 {
        let y = lu.solve(&x)?;
        let norm = y.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        x = y / norm;
        let lambda = (m * x).dot(&x);
        if (m * x - x * lambda).norm() <= 1e-9 * scale {
            return Some(x);
        }
    }
    None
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

/// The exact null vector of 8 linear constraints in 9 unknowns (a minimal sample), by
/// Gaussian elimination with partial pivoting; unit norm. `None` if the rows are
/// rank-deficient (a degenerate sample).
///
/// A fraction of the cost of an eigen-decomposition: robust estimators call it once
/// per sample.
pub fn null_vector_8x9(rows: &[[f64; 9]; 8]) -> Option<SVector<f64, 9>> {
    let mut a = *rows;
    let scale = a
        .iter()
        .flat_map(|r| r.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    // Forward elimination over the first 8 columns.
    for col in 0..8 {
        let pivot = (col..8).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 * scale {
            return None;
        }
        a.swap(col, pivot);
        let pivot_row = a[col];
        for row in a.iter_mut().skip(col + 1) {
            let f = row[col] / pivot_row[col];
            if f != 0.0 {
                for (dst, src) in row.iter_mut().zip(pivot_row.iter()).skip(col) {
                    *dst -= f * src;
                }
            }
        }
    }
    // Back substitution with x_8 = 1.
    let mut x = [0.0; 9];
    x[8] = 1.0;
    for row in (0..8).rev() {
        let mut s = -a[row][8];
        for k in row + 1..8 {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    let v = SVector::<f64, 9>::from_row_slice(&x);
    let norm = v.norm();
    (norm.is_finite() && norm > 0.0).then(|| v / norm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_minimal_null_vector_matches_the_least_squares_one() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let rows: [[f64; 9]; 8] =
            std::array::from_fn(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0)));
        let exact = null_vector_8x9(&rows).unwrap();
        let (ls, _) = null_vector_9(rows.iter().copied()).unwrap();
        let sign = exact.dot(&ls).signum();
        assert!((exact - ls * sign).norm() < 1e-8);
        for r in &rows {
            assert!(SVector::<f64, 9>::from_row_slice(r).dot(&exact).abs() < 1e-9);
        }
    }
}
