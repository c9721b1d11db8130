//! The data files kept in the repository's `data/` folder (real images with their
//! calibration, `data/stereo-chessboard/README.md` says where they come from), found
//! from any crate of the workspace, and read with errors that name the missing path.
//! Tests, benches and examples use these instead of paths of their own, so a clone
//! with nothing beside it has everything they read.

use opencv::core::{Mat, MatTraitConst};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a data file could not be read.
#[derive(Debug, Error)]
pub enum DataError {
    /// The file is not there.
    #[error("data file missing: {0} (the repository's data/ folder; see data/stereo-chessboard/README.md)")]
    Missing(PathBuf),
    /// The file is there, but OpenCV does not decode it as an image.
    #[error("data file {0} is not an image OpenCV can decode")]
    NotAnImage(PathBuf),
    /// OpenCV failed.
    #[error("reading {path}: {reason}")]
    OpenCv {
        /// The file.
        path: PathBuf,
        /// OpenCV's reason.
        reason: String,
    },
}

/// The repository's `data/` folder.
pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

/// The real stereo rig's folder: 25 pairs `leftNN.jpg`/`rightNN.jpg` of a 9x6 board,
/// `intrinsics.yml` and `extrinsics.yml`.
pub fn stereo_chessboard_dir() -> PathBuf {
    data_dir().join("stereo-chessboard")
}

/// `name` in the stereo rig's folder, or an error naming the path if it is missing.
pub fn stereo_chessboard_file(name: &str) -> Result<PathBuf, DataError> {
    existing(stereo_chessboard_dir().join(name))
}

/// `path` itself if it exists, else [`DataError::Missing`] with it.
pub fn existing(path: PathBuf) -> Result<PathBuf, DataError> {
    if path.exists() {
        Ok(path)
    } else {
        Err(DataError::Missing(path))
    }
}

/// Reads an image with OpenCV's `imread` (`flags`: `IMREAD_COLOR`, `IMREAD_GRAYSCALE`),
/// telling a missing file from one that does not decode; `imread` itself returns an
/// empty image for both.
pub fn read_image(path: &Path, flags: i32) -> Result<Mat, DataError> {
    let path = existing(path.to_path_buf())?;
    let img =
        opencv::imgcodecs::imread(path.display().to_string().as_str(), flags).map_err(|e| {
            DataError::OpenCv {
                path: path.clone(),
                reason: e.to_string(),
            }
        })?;
    if img.empty() {
        return Err(DataError::NotAnImage(path));
    }
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_file_is_named_in_the_error() {
        let err = stereo_chessboard_file("left99.jpg")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("left99.jpg") && err.contains("missing"),
            "{err}"
        );
        let err = read_image(Path::new("/nonexistent/x.png"), 1)
            .unwrap_err()
            .to_string();
        assert!(err.contains("/nonexistent/x.png"), "{err}");
    }

    #[test]
    fn a_file_that_is_not_an_image_is_told_apart_from_a_missing_one() {
        let path = stereo_chessboard_dir().join("README.md");
        let err = read_image(&path, 1).unwrap_err();
        assert!(matches!(err, DataError::NotAnImage(_)), "{err}");
    }

    #[test]
    fn the_stereo_data_set_is_in_the_repository() {
        for name in [
            "intrinsics.yml",
            "extrinsics.yml",
            "left01.jpg",
            "right25.jpg",
        ] {
            stereo_chessboard_file(name).unwrap();
        }
    }
}
