//! `sensor_msgs/Image` and `CompressedImage` into an OpenCV image (gray, or BGR as
//! OpenCV decodes), with a named reason for every message that cannot be one.

use opencv::core::{Mat, Vec3b};
use opencv::prelude::*;
use vs_ros2::messages::{CompressedImage, Image};

/// What made a message unusable; its kind is reported once, its text says why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unusable {
    /// A short, stable name of the problem (`encoding`, `truncated`, ...).
    pub kind: &'static str,
    /// What was wrong with this message.
    pub why: String,
}

fn unusable(kind: &'static str, why: String) -> Unusable {
    Unusable { kind, why }
}

/// Bytes per pixel of the encodings taken: `rgb8`, `bgr8`, `mono8` (and their
/// OpenCV-type aliases `8UC3`, `8UC1`, as `cv_bridge` writes them).
fn channels(encoding: &str) -> Option<usize> {
    match encoding {
        "rgb8" | "bgr8" | "8UC3" => Some(3),
        "mono8" | "8UC1" => Some(1),
        _ => None,
    }
}

/// A raw image: gray for `mono8`, BGR for `bgr8` and `rgb8` (swapped).
pub fn raw(msg: &Image) -> Result<Mat, Unusable> {
    let Some(ch) = channels(&msg.encoding) else {
        return Err(unusable(
            "encoding",
            format!(
                "encoding {:?} is not supported (rgb8, bgr8, mono8)",
                msg.encoding
            ),
        ));
    };
    let (w, h, step) = (msg.width as usize, msg.height as usize, msg.step as usize);
    let row = w * ch;
    if w == 0 || h == 0 || step < row {
        return Err(unusable(
            "size",
            format!(
                "a {w}x{h} {} image with step {step} (a row needs {row} bytes)",
                msg.encoding
            ),
        ));
    }
    let needed = step * h;
    if msg.data.len() < needed {
        return Err(unusable(
            "truncated",
            format!(
                "truncated: {} bytes of data for a {w}x{h} {} image with step {step}, which needs {needed}",
                msg.data.len(),
                msg.encoding
            ),
        ));
    }
    let packed: std::borrow::Cow<[u8]> = if step == row {
        (&msg.data[..needed]).into()
    } else {
        msg.data[..needed]
            .chunks(step)
            .flat_map(|r| &r[..row])
            .copied()
            .collect::<Vec<u8>>()
            .into()
    };
    let built = if ch == 1 {
        Mat::new_rows_cols_with_bytes::<u8>(h as i32, w as i32, &packed).and_then(|m| m.try_clone())
    } else {
        Mat::new_rows_cols_with_bytes::<Vec3b>(h as i32, w as i32, &packed).and_then(|m| {
            if msg.encoding == "rgb8" {
                let mut bgr = Mat::default();
                opencv::imgproc::cvt_color(&m, &mut bgr, opencv::imgproc::COLOR_RGB2BGR, 0)?;
                Ok(bgr)
            } else {
                m.try_clone()
            }
        })
    };
    built.map_err(|e| unusable("opencv", format!("OpenCV could not take the image: {e}")))
}

/// A compressed image (JPEG or PNG, as `image_transport`'s `compressed` writes
/// them), decoded as OpenCV does from a file: gray stays gray, colour is BGR.
pub fn compressed(msg: &CompressedImage) -> Result<Mat, Unusable> {
    let format = msg.format.to_ascii_lowercase();
    if !["jpeg", "jpg", "png"].iter().any(|f| format.contains(f)) {
        return Err(unusable(
            "format",
            format!("format {:?} is not supported (jpeg, png)", msg.format),
        ));
    }
    let bytes = opencv::core::Vector::<u8>::from_slice(&msg.data);
    let image = opencv::imgcodecs::imdecode(&bytes, opencv::imgcodecs::IMREAD_UNCHANGED)
        .map_err(|e| unusable("decode", format!("does not decode: {e}")))?;
    if image.empty() {
        return Err(unusable(
            "decode",
            format!(
                "{} bytes that do not decode as {:?}",
                msg.data.len(),
                msg.format
            ),
        ));
    }
    Ok(image)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(encoding: &str, w: u32, h: u32, step: u32, data: Vec<u8>) -> Image {
        Image {
            width: w,
            height: h,
            encoding: encoding.into(),
            step,
            data,
            ..Default::default()
        }
    }

    #[test]
    fn rgb_becomes_bgr_and_row_padding_is_dropped() {
        let m = raw(&image("rgb8", 2, 1, 8, vec![1, 2, 3, 4, 5, 6, 0, 0])).unwrap();
        assert_eq!(m.data_bytes().unwrap(), &[3, 2, 1, 6, 5, 4]);
        let g = raw(&image("mono8", 3, 2, 4, vec![1, 2, 3, 9, 4, 5, 6, 9])).unwrap();
        assert_eq!(g.data_bytes().unwrap(), &[1, 2, 3, 4, 5, 6]);
    }

    #[test]
    fn a_wrong_encoding_a_bad_step_and_truncated_data_are_named() {
        let e = raw(&image("yuv422", 2, 2, 4, vec![0; 8])).unwrap_err();
        assert_eq!(e.kind, "encoding");
        assert!(e.why.contains("yuv422"), "{}", e.why);
        assert_eq!(
            raw(&image("bgr8", 4, 2, 6, vec![0; 12])).unwrap_err().kind,
            "size"
        );
        let t = raw(&image("bgr8", 4, 2, 12, vec![0; 20])).unwrap_err();
        assert_eq!(t.kind, "truncated");
        assert!(
            t.why.contains("20 bytes") && t.why.contains("needs 24"),
            "{}",
            t.why
        );
    }

    #[test]
    fn png_decodes_and_garbage_does_not() {
        let gray = Mat::new_rows_cols_with_default(
            3,
            4,
            opencv::core::CV_8UC1,
            opencv::core::Scalar::all(42.0),
        )
        .unwrap();
        let mut png = opencv::core::Vector::<u8>::new();
        opencv::imgcodecs::imencode(".png", &gray, &mut png, &Default::default()).unwrap();
        let msg = CompressedImage {
            format: "mono8; png compressed".into(),
            data: png.to_vec(),
            ..Default::default()
        };
        let m = compressed(&msg).unwrap();
        assert_eq!((m.cols(), m.rows(), m.channels()), (4, 3, 1));
        let bad = CompressedImage {
            format: "jpeg".into(),
            data: vec![1, 2, 3],
            ..Default::default()
        };
        assert_eq!(compressed(&bad).unwrap_err().kind, "decode");
        let theora = CompressedImage {
            format: "theora".into(),
            ..Default::default()
        };
        assert_eq!(compressed(&theora).unwrap_err().kind, "format");
    }
}
