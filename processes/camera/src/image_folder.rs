//! The image files a `file` backend path names: a folder (every image in it) or a
//! folder and a file-name pattern with one `*`, in name order.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// File extensions read as images (OpenCV's `imread` reads them all), lower case.
pub const IMAGE_EXTENSIONS: [&str; 7] = ["png", "jpg", "jpeg", "bmp", "tif", "tiff", "pgm"];

/// Whether `path` is a pattern (its file name holds a `*`) rather than a file.
pub fn is_pattern(path: &Path) -> bool {
    path.file_name()
        .is_some_and(|n| n.to_string_lossy().contains('*'))
}

/// Whether `name` matches `pattern`, which holds at most one `*`.
fn matches(pattern: &str, name: &str) -> bool {
    match pattern.split_once('*') {
        None => pattern == name,
        Some((head, tail)) => {
            name.len() >= head.len() + tail.len() && name.starts_with(head) && name.ends_with(tail)
        }
    }
}

fn is_image(path: &Path) -> bool {
    path.extension().is_some_and(|e| {
        IMAGE_EXTENSIONS.contains(&e.to_string_lossy().to_ascii_lowercase().as_str())
    })
}

/// The images `path` names, sorted by file name; an error if there are none.
pub fn list_images(path: &Path) -> Result<Vec<PathBuf>> {
    let (dir, pattern) = if is_pattern(path) {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        (
            dir,
            path.file_name().map(|n| n.to_string_lossy().to_string()),
        )
    } else {
        (path, None)
    };
    let entries = std::fs::read_dir(dir).with_context(|| format!("list {}", dir.display()))?;
    let mut files = Vec::new();
    for entry in entries {
        let p = entry
            .with_context(|| format!("list {}", dir.display()))?
            .path();
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        if p.is_file() && is_image(&p) && pattern.as_deref().is_none_or(|pat| matches(pat, &name)) {
            files.push(p);
        }
    }
    files.sort();
    if files.is_empty() {
        bail!(
            "{}: no images ({})",
            path.display(),
            IMAGE_EXTENSIONS.join(", ")
        );
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pattern_matches_its_head_and_tail_only() {
        assert!(matches("left*.jpg", "left01.jpg"));
        assert!(matches("left*.jpg", "left.jpg"));
        assert!(!matches("left*.jpg", "right01.jpg"));
        assert!(!matches("left*.jpg", "left01.png"));
        assert!(!matches("ab*ba", "aba"), "head and tail must not overlap");
        assert!(matches("exact.png", "exact.png"));
    }

    #[test]
    fn a_folder_lists_its_images_in_name_order_and_a_pattern_filters_them() {
        let dir = std::env::temp_dir().join(format!("vs-camera-folder-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for name in ["b02.png", "a01.png", "b01.JPG", "notes.txt"] {
            std::fs::write(dir.join(name), b"x").unwrap();
        }
        let names = |v: Vec<PathBuf>| {
            v.iter()
                .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
                .collect::<Vec<_>>()
        };
        assert_eq!(
            names(list_images(&dir).unwrap()),
            ["a01.png", "b01.JPG", "b02.png"]
        );
        assert_eq!(
            names(list_images(&dir.join("b*")).unwrap()),
            ["b01.JPG", "b02.png"]
        );
        let err = list_images(&dir.join("c*.png")).unwrap_err().to_string();
        assert!(err.contains("no images"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
