//! An 8-bit gray image borrowed from its pixels, with bilinear sampling.

/// A gray image borrowed as bytes, row-major.
#[derive(Debug, Clone, Copy)]
pub struct GrayImage<'a> {
    /// `width * height` bytes.
    pub pixels: &'a [u8],
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

impl<'a> GrayImage<'a> {
    /// The pixels of an 8-bit single-channel, continuous `Mat`, borrowed.
    pub fn of_mat(m: &'a opencv::core::Mat) -> opencv::Result<Self> {
        use opencv::prelude::*;
        Ok(Self {
            pixels: m.data_bytes()?,
            width: m.cols() as usize,
            height: m.rows() as usize,
        })
    }
}

impl GrayImage<'_> {
    /// The gray level at pixel `(x, y)`, which must be inside the image.
    pub fn at(&self, x: usize, y: usize) -> f32 {
        f32::from(self.pixels[y * self.width + x])
    }

    /// Bilinear interpolation; `None` outside the image.
    pub fn sample(&self, x: f64, y: f64) -> Option<f32> {
        if !(x >= 0.0 && y >= 0.0) {
            return None;
        }
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        if x0 + 1 >= self.width || y0 + 1 >= self.height {
            return None;
        }
        let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let top = self.at(x0, y0) * (1.0 - fx) + self.at(x0 + 1, y0) * fx;
        let bottom = self.at(x0, y0 + 1) * (1.0 - fx) + self.at(x0 + 1, y0 + 1) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }
}
