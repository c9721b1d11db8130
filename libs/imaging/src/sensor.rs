//! Sensor effects on a rendered frame: blur and pixel noise.

use opencv::core::{Mat, Size, BORDER_REFLECT_101, CV_8UC1};
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Offsets into the noise table: 2^16.
const NOISE_TABLE_LEN: usize = 1 << 16;
/// Bytes noised from one offset: a run of the table read in order, which the
/// compiler vectorises (a byte-by-byte stride through the table did not: 1 ms of
/// the simulated camera's 2.2 ms per frame).
const NOISE_RUN: usize = 1024;

/// Gaussian pixel noise, drawn from a precomputed table, in runs of [`NOISE_RUN`]
/// bytes each from its own random offset: drawing 921,600 fresh normals per frame
/// would cost more than rendering it.
#[derive(Debug, Clone)]
pub struct PixelNoise {
    table: Vec<i16>,
    rng: ChaCha8Rng,
}

impl PixelNoise {
    /// Noise of standard deviation `std_gray`, seeded; `None` if `std_gray` is 0.
    pub fn new(std_gray: f64, seed: u64) -> Option<Self> {
        let normal = Normal::new(0.0, std_gray).ok().filter(|_| std_gray > 0.0)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let table = (0..NOISE_TABLE_LEN + NOISE_RUN)
            .map(|_| normal.sample(&mut rng).round().clamp(-255.0, 255.0) as i16)
            .collect();
        Some(Self { table, rng })
    }

    /// Adds noise to every byte of `pixels`, saturating.
    pub fn apply(&mut self, pixels: &mut [u8]) {
        let Self { table, rng } = self;
        for run in pixels.chunks_mut(NOISE_RUN) {
            let k = rng.random_range(0..NOISE_TABLE_LEN);
            let noise = &table[k..k + run.len()];
            for (p, n) in run.iter_mut().zip(noise) {
                *p = (i16::from(*p) + n).clamp(0, 255) as u8;
            }
        }
    }
}

/// Gaussian blur of an 8-bit gray image in `gray` (`width * height` bytes), in place.
pub fn blur_gray(
    gray: &mut [u8],
    width: usize,
    height: usize,
    sigma_px: f64,
) -> opencv::Result<()> {
    let src = Mat::from_slice(gray)?
        .reshape(1, height as i32)?
        .try_clone()?;
    debug_assert_eq!(src.typ(), CV_8UC1);
    let mut dst = Mat::default();
    opencv::imgproc::gaussian_blur(
        &src,
        &mut dst,
        Size::new(0, 0),
        sigma_px,
        sigma_px,
        BORDER_REFLECT_101,
    )?;
    gray.copy_from_slice(dst.data_bytes()?);
    debug_assert_eq!(width * height, gray.len());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_the_requested_spread() {
        let mut noise = PixelNoise::new(4.0, 3).unwrap();
        let mut px = vec![128u8; 200_000];
        noise.apply(&mut px);
        let n = px.len() as f64;
        let mean = px.iter().map(|&p| f64::from(p)).sum::<f64>() / n;
        let var = px
            .iter()
            .map(|&p| (f64::from(p) - mean).powi(2))
            .sum::<f64>()
            / n;
        assert!((mean - 128.0).abs() < 0.1, "{mean}");
        assert!((var.sqrt() - 4.0).abs() < 0.2, "{}", var.sqrt());
        assert!(PixelNoise::new(0.0, 3).is_none());
    }
}
