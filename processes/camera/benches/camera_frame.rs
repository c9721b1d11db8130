//! What the simulated camera's own stage (`camera`: `capture_ns` to `camera_out_ns`)
//! is made of, per frame: initialising the 2.8 MB frame in place (on a slot's first
//! loan; later loans reset the fields only, timed beside it), rendering the board,
//! and the pixel noise, at poses along a three-step run from `(2, 1, 0.3 pi)`. The
//! noise is timed beside the per-byte strided table walk it replaced (the baseline,
//! in the same run). Single-threaded; mean and p99 in ms.
//!
//! `cargo bench -p vs-camera --bench camera_frame`

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;
use vs_deployment::SceneConfig;
use vs_imaging::sensor::PixelNoise;
use vs_imaging::Renderer;
use vs_ipc_types::ImageFrame;

/// The noise before: one table entry per byte at an odd stride (not vectorised).
fn strided_noise(table: &[i16], rng: &mut ChaCha8Rng, pixels: &mut [u8]) {
    let len = 1 << 16;
    let mut k = rng.random_range(0..len);
    let stride = 2 * rng.random_range(0..len / 2) + 1;
    for p in pixels {
        *p = (i16::from(*p) + table[k]).clamp(0, 255) as u8;
        k = (k + stride) % len;
    }
}

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (mean, v[((v.len() - 1) as f64 * 0.99).round() as usize])
}

fn main() {
    let s = SceneConfig::default();
    let r = Renderer::new(s.camera, s.target);
    let (w, h) = r.size_px();
    let mut sc = vs_sim::Scenario::paper(vs_laws::Strategy::ThreeStep).expect("scenario");
    sc.scene = s.target.scene();
    sc.control.step3.g_t = 3000.0;
    let run = vs_sim::simulate(&sc, s.initial_pose.pose()).expect("run");
    let poses: Vec<_> = run
        .trajectory
        .iter()
        .step_by((run.trajectory.len() / 600).max(1))
        .map(|x| x.pose)
        .collect();
    let mut frame = ImageFrame::new_boxed();
    let mut noise = PixelNoise::new(1.0, 7).expect("noise");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let table: Vec<i16> = (0..1 << 16).map(|i| (i % 5) as i16 - 2).collect();
    let (mut init, mut reset, mut render, mut runs, mut strided) =
        (vec![], vec![], vec![], vec![], vec![]);
    for pose in &poses {
        // SAFETY: a boxed, initialised frame viewed as the uninitialised slot a loan
        // hands the camera.
        let slot = unsafe {
            &mut *(frame.as_mut() as *mut ImageFrame).cast::<std::mem::MaybeUninit<ImageFrame>>()
        };
        let tr = Instant::now();
        // SAFETY: the boxed frame's bytes are all initialised.
        std::hint::black_box(unsafe { ImageFrame::reset_fields_in_place(slot) });
        reset.push(tr.elapsed().as_secs_f64() * 1e3);
        let t0 = Instant::now();
        let f = ImageFrame::init_in_place(slot);
        let t1 = Instant::now();
        r.render_rgb(pose, &mut f.pixels[..3 * w * h]);
        let t2 = Instant::now();
        noise.apply(&mut f.pixels[..3 * w * h]);
        let t3 = Instant::now();
        strided_noise(&table, &mut rng, &mut f.pixels[..3 * w * h]);
        let t4 = Instant::now();
        init.push((t1 - t0).as_secs_f64() * 1e3);
        render.push((t2 - t1).as_secs_f64() * 1e3);
        runs.push((t3 - t2).as_secs_f64() * 1e3);
        strided.push((t4 - t3).as_secs_f64() * 1e3);
    }
    println!("{} frames of {w}x{h} RGB", poses.len());
    println!("| part | mean (ms) | p99 (ms) |\n|---|---|---|");
    for (name, v) in [
        ("init_in_place (2.8 MB; a slot's first loan)", init),
        ("reset_fields_in_place (a slot loaned again)", reset),
        ("render_rgb", render),
        ("noise, runs of 1024 (now)", runs.clone()),
        ("noise, strided (before)", strided.clone()),
    ] {
        let (m, p) = stats(v);
        println!("| {name} | {m:.3} | {p:.3} |");
    }
    let ratio = stats(strided).0 / stats(runs).0;
    println!("noise: the strided walk takes {ratio:.1}x the runs");
}
