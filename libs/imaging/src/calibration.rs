//! Camera calibration read from OpenCV FileStorage files.

use nalgebra::{Matrix3, Vector3};
use opencv::core::{FileStorage, FileStorage_Mode, Mat, MatTraitConst};
use opencv::prelude::*;
use std::path::Path;
use thiserror::Error;

/// Why a calibration could not be read.
#[derive(Debug, Error)]
pub enum CalibrationError {
    /// The file could not be opened or parsed by OpenCV.
    #[error("cannot read calibration {path}: {reason}")]
    Open {
        /// The file.
        path: String,
        /// OpenCV's reason.
        reason: String,
    },
    /// A required matrix is missing or has the wrong shape.
    #[error("calibration {path}: `{key}` {reason}")]
    Key {
        /// The file.
        path: String,
        /// The matrix name.
        key: String,
        /// What is wrong.
        reason: String,
    },
}

/// Intrinsics and distortion of one camera, in OpenCV's model.
#[derive(Debug, Clone)]
pub struct CameraCalibration {
    /// The camera matrix `K`.
    pub k: Matrix3<f64>,
    /// Distortion coefficients, as OpenCV lists them (4 to 14).
    pub distortion: Vec<f64>,
}

impl CameraCalibration {
    /// `K` as an OpenCV matrix.
    pub fn k_mat(&self) -> opencv::Result<Mat> {
        Mat::from_slice_2d(&[
            [self.k[(0, 0)], self.k[(0, 1)], self.k[(0, 2)]],
            [self.k[(1, 0)], self.k[(1, 1)], self.k[(1, 2)]],
            [self.k[(2, 0)], self.k[(2, 1)], self.k[(2, 2)]],
        ])
    }

    /// The distortion coefficients as an OpenCV row vector.
    pub fn distortion_mat(&self) -> opencv::Result<Mat> {
        Mat::from_slice(&self.distortion)?.try_clone()
    }
}

fn read_matrix(
    fs: &FileStorage,
    path: &str,
    key: &str,
) -> Result<(Vec<f64>, i32, i32), CalibrationError> {
    let err = |reason: String| CalibrationError::Key {
        path: path.into(),
        key: key.into(),
        reason,
    };
    let node = fs.get(key).map_err(|e| err(e.to_string()))?;
    if node.empty().unwrap_or(true) {
        return Err(err("is missing".into()));
    }
    let m = node.mat().map_err(|e| err(e.to_string()))?;
    let (rows, cols) = (m.rows(), m.cols());
    let mut f = Mat::default();
    m.convert_to(&mut f, opencv::core::CV_64F, 1.0, 0.0)
        .map_err(|e| err(e.to_string()))?;
    let data = f
        .data_typed::<f64>()
        .map_err(|e| err(e.to_string()))?
        .to_vec();
    Ok((data, rows, cols))
}

fn open(path: &Path) -> Result<(FileStorage, String), CalibrationError> {
    let p = path.display().to_string();
    // OpenCV names neither a missing file nor a directory plainly ("Assertion failed:
    // buf"), so both are told here.
    let unreadable = match std::fs::metadata(path) {
        Err(e) => Some(e.to_string()),
        Ok(m) if m.is_dir() => {
            Some("a directory, not a calibration file (OpenCV FileStorage YAML or XML)".into())
        }
        Ok(_) => None,
    };
    if let Some(reason) = unreadable {
        return Err(CalibrationError::Open { path: p, reason });
    }
    let fs = FileStorage::new(&p, FileStorage_Mode::READ as i32, "").map_err(|e| {
        CalibrationError::Open {
            path: p.clone(),
            reason: e.to_string(),
        }
    })?;
    if !fs.is_opened().unwrap_or(false) {
        return Err(CalibrationError::Open {
            path: p,
            reason: "not found or not FileStorage".into(),
        });
    }
    Ok((fs, p))
}

fn matrix3(
    data: &[f64],
    rows: i32,
    cols: i32,
    path: &str,
    key: &str,
) -> Result<Matrix3<f64>, CalibrationError> {
    if (rows, cols) != (3, 3) || data.len() != 9 || data.iter().any(|x| !x.is_finite()) {
        return Err(CalibrationError::Key {
            path: path.into(),
            key: key.into(),
            reason: format!("must be a finite 3x3 matrix, is {rows}x{cols}"),
        });
    }
    Ok(Matrix3::from_row_slice(data))
}

/// Reads camera `index` (1 or 2: `M1`/`D1` or `M2`/`D2`) of a stereo intrinsics file.
pub fn read_intrinsics(path: &Path, index: u8) -> Result<CameraCalibration, CalibrationError> {
    let (fs, p) = open(path)?;
    read_pair(&fs, &p, &format!("M{index}"), &format!("D{index}"))
}

/// Reads one camera's calibration: `camera_matrix` and `distortion_coefficients` (what
/// OpenCV's calibration sample writes), or else `M1` and `D1` (a stereo file's left
/// camera).
pub fn read_camera(path: &Path) -> Result<CameraCalibration, CalibrationError> {
    let (fs, p) = open(path)?;
    let has = |key: &str| fs.get(key).ok().is_some_and(|n| !n.empty().unwrap_or(true));
    if has("camera_matrix") {
        read_pair(&fs, &p, "camera_matrix", "distortion_coefficients")
    } else if has("M1") {
        read_pair(&fs, &p, "M1", "D1")
    } else {
        Err(CalibrationError::Key {
            path: p,
            key: "camera_matrix".into(),
            reason: "is missing (and so is `M1`)".into(),
        })
    }
}

impl CameraCalibration {
    /// A distortion-free camera with the intrinsics of `c`.
    pub fn ideal(c: &vs_geometry::PinholeCamera) -> Self {
        Self {
            k: Matrix3::new(c.fx_px, 0.0, c.cx_px, 0.0, c.fy_px, c.cy_px, 0.0, 0.0, 1.0),
            distortion: vec![0.0; 5],
        }
    }

    /// The calibration a deployment's `[scene]` describes: its `calibration_file`, or
    /// else its ideal `camera`.
    pub fn for_scene(
        camera: &vs_geometry::PinholeCamera,
        calibration_file: Option<&Path>,
    ) -> Result<Self, CalibrationError> {
        match calibration_file {
            Some(path) => read_camera(path),
            None => Ok(Self::ideal(camera)),
        }
    }
}

fn read_pair(
    fs: &FileStorage,
    p: &str,
    mk: &str,
    dk: &str,
) -> Result<CameraCalibration, CalibrationError> {
    let p = p.to_string();
    let (m, r, c) = read_matrix(fs, &p, mk)?;
    let k = matrix3(&m, r, c, &p, mk)?;
    check_camera_matrix(&k, &p, mk)?;
    let (distortion, rows, cols) = read_matrix(fs, &p, dk)?;
    if rows != 1 && cols != 1 {
        return Err(CalibrationError::Key {
            path: p,
            key: dk.into(),
            reason: format!("must be a row or a column, is {rows}x{cols}"),
        });
    }
    if let Some(i) = distortion.iter().position(|d| !d.is_finite()) {
        return Err(CalibrationError::Key {
            path: p,
            key: dk.into(),
            reason: format!("coefficient {i} is {}", distortion[i]),
        });
    }
    if ![4, 5, 8, 12, 14].contains(&distortion.len()) {
        return Err(CalibrationError::Key {
            path: p,
            key: dk.into(),
            reason: format!(
                "has {} coefficients; OpenCV takes 4, 5, 8, 12 or 14",
                distortion.len()
            ),
        });
    }
    Ok(CameraCalibration { k, distortion })
}

/// A camera matrix is `[fx s cx; 0 fy cy; 0 0 1]` with positive focal lengths: anything
/// else (a transposed or unnormalised matrix, a zero focal length) would project every
/// point wrongly without any error later.
fn check_camera_matrix(k: &Matrix3<f64>, path: &str, key: &str) -> Result<(), CalibrationError> {
    let reason = if !(k[(0, 0)] > 0.0 && k[(1, 1)] > 0.0) {
        Some(format!(
            "focal lengths must be positive, are {} and {}",
            k[(0, 0)],
            k[(1, 1)]
        ))
    } else if k[(1, 0)] != 0.0 || k[(2, 0)] != 0.0 || k[(2, 1)] != 0.0 || k[(2, 2)] != 1.0 {
        Some(format!(
            "must be upper triangular with a last row of 0 0 1, has rows {:?} {:?}",
            [k[(1, 0)], k[(1, 1)], k[(1, 2)]],
            [k[(2, 0)], k[(2, 1)], k[(2, 2)]]
        ))
    } else {
        None
    };
    match reason {
        Some(reason) => Err(CalibrationError::Key {
            path: path.into(),
            key: key.into(),
            reason,
        }),
        None => Ok(()),
    }
}

/// Reads `R`, `T` of a stereo extrinsics file (`x_right = R x_left + T`).
pub fn read_extrinsics(path: &Path) -> Result<(Matrix3<f64>, Vector3<f64>), CalibrationError> {
    let (fs, p) = open(path)?;
    let (r, rr, rc) = read_matrix(&fs, &p, "R")?;
    let r = matrix3(&r, rr, rc, &p, "R")?;
    let (t, _, _) = read_matrix(&fs, &p, "T")?;
    if t.len() != 3 {
        return Err(CalibrationError::Key {
            path: p,
            key: "T".into(),
            reason: "must have 3 entries".into(),
        });
    }
    Ok((r, Vector3::new(t[0], t[1], t[2])))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file_with(m1: &str, d1: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.yml");
        std::fs::write(
            &path,
            format!("%YAML:1.0\n---\nM1: !!opencv-matrix\n   {m1}\nD1: !!opencv-matrix\n   {d1}\n"),
        )
        .unwrap();
        (dir, path)
    }

    const GOOD_K: &str =
        "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]";
    const GOOD_D: &str = "rows: 1\n   cols: 5\n   dt: d\n   data: [ 0.1, -0.2, 0., 0., 0.05 ]";

    fn refusal(m1: &str, d1: &str) -> String {
        let (_dir, path) = file_with(m1, d1);
        read_camera(&path).unwrap_err().to_string()
    }

    #[test]
    fn a_good_calibration_reads() {
        let (_dir, path) = file_with(GOOD_K, GOOD_D);
        let cal = read_camera(&path).unwrap();
        assert_eq!(cal.k[(0, 2)], 320.0);
        assert_eq!(cal.distortion.len(), 5);
    }

    #[test]
    fn a_calibration_with_a_wrong_shape_or_nans_is_refused_naming_the_key() {
        for (m1, d1, key, says) in [
            ("rows: 2\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240. ]", GOOD_D, "M1", "3x3"),
            ("rows: 3\n   cols: 3\n   dt: d\n   data: [ .NaN, 0., 320., 0., 500., 240., 0., 0., 1. ]", GOOD_D, "M1", "finite"),
            ("rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 0., 0., 500., 0., 320., 240., 1. ]", GOOD_D, "M1", "upper triangular"),
            ("rows: 3\n   cols: 3\n   dt: d\n   data: [ 0., 0., 320., 0., 500., 240., 0., 0., 1. ]", GOOD_D, "M1", "positive"),
            (GOOD_K, "rows: 1\n   cols: 5\n   dt: d\n   data: [ 0.1, .NaN, 0., 0., 0. ]", "D1", "coefficient 1"),
            (GOOD_K, "rows: 1\n   cols: 5\n   dt: d\n   data: [ 0.1, .Inf, 0., 0., 0. ]", "D1", "coefficient 1"),
            (GOOD_K, "rows: 1\n   cols: 3\n   dt: d\n   data: [ 0.1, 0., 0. ]", "D1", "3 coefficients"),
            (GOOD_K, "rows: 2\n   cols: 4\n   dt: d\n   data: [ 0.1, 0., 0., 0., 0., 0., 0., 0. ]", "D1", "2x4"),
        ] {
            let err = refusal(m1, d1);
            assert!(err.contains(&format!("`{key}`")) && err.contains(says), "{key} {says}: {err}");
        }
    }

    #[test]
    fn a_missing_or_unparsable_file_is_refused_naming_it() {
        let err = read_camera(Path::new("/nonexistent/cal.yml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("/nonexistent/cal.yml"), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let junk = dir.path().join("junk.yml");
        std::fs::write(&junk, "%YAML:1.0\n---\nM1: [ unterminated\n").unwrap();
        let err = read_camera(&junk).unwrap_err().to_string();
        assert!(err.contains("junk.yml"), "{err}");
        let err = read_camera(dir.path()).unwrap_err().to_string();
        assert!(err.contains("a directory"), "{err}");
    }
}
