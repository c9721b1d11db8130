//! An OpenCV image into a (loaned, shared-memory) `ImageFrame`, converted straight
//! into the frame's buffer: BGR and BGRA become RGB8, gray stays gray.

use anyhow::{bail, Result};
use opencv::core::{Mat, Vec3b, CV_8U};
use opencv::imgproc;
use opencv::prelude::*;
use vs_ipc_types::{ImageFrame, PixelFormat};

/// Writes `image` (8-bit, 1, 3 or 4 channels as OpenCV decodes: gray, BGR, BGRA) into
/// `frame` and sets its size and format. `expected` is the camera's `(width, height)`:
/// an image of another size is an error, since its calibration would not apply.
pub fn fill_frame(frame: &mut ImageFrame, image: &Mat, expected: (u32, u32)) -> Result<()> {
    let (w, h) = (image.cols(), image.rows());
    if (w as u32, h as u32) != expected {
        bail!(
            "a {w}x{h} image from a camera configured as {}x{}",
            expected.0,
            expected.1
        );
    }
    if image.depth() != CV_8U {
        bail!(
            "an image of depth {} (OpenCV code); only 8-bit images are supported",
            image.depth()
        );
    }
    (frame.width_px, frame.height_px) = (w as u32, h as u32);
    if !frame.fits() {
        bail!("a {w}x{h} image exceeds the frame buffer");
    }
    let pixels = (w * h) as usize;
    let code = match image.channels() {
        1 => {
            frame.format = PixelFormat::Gray8.into();
            let src = if image.is_continuous() {
                image.clone()
            } else {
                image.try_clone()?
            };
            frame.pixels[..pixels].copy_from_slice(src.data_bytes()?);
            return Ok(());
        }
        3 => imgproc::COLOR_BGR2RGB,
        4 => imgproc::COLOR_BGRA2RGB,
        n => bail!("an image with {n} channels"),
    };
    frame.format = PixelFormat::Rgb8.into();
    let buffer = &mut frame.pixels[..3 * pixels];
    let start = buffer.as_ptr();
    let mut target = Mat::new_rows_cols_with_bytes_mut::<Vec3b>(h, w, buffer)?;
    imgproc::cvt_color(image, &mut target, code, 0)?;
    // cvt_color writes into the frame only if it did not reallocate its output.
    if target.data() != start {
        bail!("OpenCV reallocated the frame's buffer");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Scalar, CV_8UC3};

    #[test]
    fn bgr_becomes_rgb_in_the_frame_and_a_wrong_size_is_refused() {
        let mut frame = ImageFrame::new_boxed();
        let bgr =
            Mat::new_rows_cols_with_default(4, 6, CV_8UC3, Scalar::new(10.0, 20.0, 30.0, 0.0))
                .unwrap();
        fill_frame(&mut frame, &bgr, (6, 4)).unwrap();
        assert_eq!(
            (frame.width_px, frame.height_px, frame.format),
            (6, 4, PixelFormat::Rgb8.into())
        );
        assert_eq!(&frame.pixels[..6], &[30, 20, 10, 30, 20, 10]);
        assert_eq!(frame.used_bytes(), 72);
        let err = fill_frame(&mut frame, &bgr, (640, 480))
            .unwrap_err()
            .to_string();
        assert!(err.contains("6x4 image"), "{err}");
    }

    #[test]
    fn gray_stays_gray() {
        let mut frame = ImageFrame::new_boxed();
        let gray = Mat::new_rows_cols_with_default(3, 5, opencv::core::CV_8UC1, Scalar::all(77.0))
            .unwrap();
        fill_frame(&mut frame, &gray, (5, 3)).unwrap();
        assert_eq!(frame.format, PixelFormat::Gray8);
        assert!(frame.pixels[..15].iter().all(|&p| p == 77));
    }
}
