//! A calibration written as OpenCV FileStorage YAML, the form
//! [`read_camera`](crate::calibration::read_camera) reads (`camera_matrix`,
//! `distortion_coefficients`, and the image size it holds for).

use crate::calibration::{read_camera, CalibrationError, CameraCalibration};
use opencv::core::{FileStorage, FileStorage_Mode};
use opencv::prelude::*;
use std::path::Path;

/// Writes `cal`, which holds for images of `size_px` (width, height), to `path`, with
/// `comment` (one line, where it came from) above it, and reads it back: an error
/// unless the file reads back as exactly `cal`.
pub fn write_camera(
    path: &Path,
    cal: &CameraCalibration,
    size_px: (u32, u32),
    comment: &str,
) -> Result<(), CalibrationError> {
    let p = path.display().to_string();
    let err = |reason: String| CalibrationError::Open {
        path: p.clone(),
        reason,
    };
    let cv = |e: opencv::Error| err(e.to_string());
    let mut fs = FileStorage::new(&p, FileStorage_Mode::WRITE as i32, "").map_err(cv)?;
    if !fs.is_opened().map_err(cv)? {
        return Err(err("cannot be created".into()));
    }
    let width = i32::try_from(size_px.0).map_err(|e| err(e.to_string()))?;
    let height = i32::try_from(size_px.1).map_err(|e| err(e.to_string()))?;
    fs.write_comment(&comment.replace('\n', " "), false)
        .map_err(cv)?;
    fs.write_i32("image_width", width).map_err(cv)?;
    fs.write_i32("image_height", height).map_err(cv)?;
    fs.write_mat("camera_matrix", &cal.k_mat().map_err(cv)?)
        .map_err(cv)?;
    let d = cal
        .distortion_mat()
        .map_err(cv)?
        .reshape(1, 1)
        .map_err(cv)?
        .try_clone()
        .map_err(cv)?;
    fs.write_mat("distortion_coefficients", &d).map_err(cv)?;
    fs.release().map_err(cv)?;
    let back = read_camera(path)?;
    if back.k != cal.k || back.distortion != cal.distortion {
        return Err(err(format!(
            "reads back as K {:?}, D {:?}, not K {:?}, D {:?}",
            back.k, back.distortion, cal.k, cal.distortion
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn a_written_calibration_reads_back_exactly() {
        let dir = tempfile::tempdir().unwrap();
        for distortion in [
            vec![0.0; 5],
            vec![-0.28, 0.071, 1e-3, -2.5e-4, 0.0, 0.1, 0.2, 1.0 / 3.0],
        ] {
            let cal = CameraCalibration {
                k: Matrix3::new(
                    532.795, 0.0, 342.4584, 0.0, 532.919, 233.9011, 0.0, 0.0, 1.0,
                ),
                distortion,
            };
            let path = dir.path().join("cal.yml");
            write_camera(&path, &cal, (640, 480), "from a test").unwrap();
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(
                text.contains("# from a test") && text.contains("image_width: 640"),
                "{text}"
            );
        }
    }

    #[test]
    fn a_folder_that_does_not_exist_is_an_error_naming_the_file() {
        let cal = CameraCalibration {
            k: Matrix3::identity(),
            distortion: vec![0.0; 5],
        };
        let e = write_camera(Path::new("/nonexistent/dir/cal.yml"), &cal, (2, 2), "x").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/dir/cal.yml"), "{e}");
    }
}
