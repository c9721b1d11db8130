//! Per-frame latency on real 640x512 frames and on frames without a board: ours
//! (detection, and tracking) beside OpenCV's default `findChessboardCorners` +
//! `cornerSubPix` on the same frames, single-threaded. Median and p99 in ms.
//!
//! `cargo bench -p vs-features --bench per_frame`

use opencv::core::{Mat, Point2f, Scalar, Size, Vector, CV_8UC1, CV_8UC3};
use opencv::prelude::*;
use opencv::{calib3d, imgcodecs, imgproc};
use std::time::Instant;
use vs_features::board::chessboard::BoardSize;
use vs_features::board::frame_processor::{FrameConfig, FrameProcessor};
use vs_imaging::calibration::read_intrinsics;

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let p = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (p(0.5), p(0.99))
}

fn opencv_default(img: &Mat) -> bool {
    let mut gray = Mat::default();
    if img.channels() == 1 {
        gray = img.clone();
    } else {
        imgproc::cvt_color(img, &mut gray, imgproc::COLOR_BGR2GRAY, 0).expect("gray");
    }
    let mut c = Vector::<Point2f>::new();
    let found = calib3d::find_chessboard_corners(
        &gray,
        Size::new(9, 6),
        &mut c,
        calib3d::CALIB_CB_ADAPTIVE_THRESH | calib3d::CALIB_CB_NORMALIZE_IMAGE,
    )
    .expect("detect");
    if found {
        let crit = opencv::core::TermCriteria::new(3, 30, 0.01).expect("criteria");
        imgproc::corner_sub_pix(&gray, &mut c, Size::new(11, 11), Size::new(-1, -1), crit)
            .expect("refine");
    }
    found
}

fn main() {
    let _ = opencv::core::set_num_threads(1);
    let dir = vs_imaging::repo_data::stereo_chessboard_dir();
    let cal = read_intrinsics(&dir.join("intrinsics.yml"), 1).unwrap_or_else(|e| panic!("{e}"));
    let frames: Vec<Mat> = (1..=25)
        .map(|i| {
            vs_imaging::repo_data::read_image(
                &dir.join(format!("left{i:02}.jpg")),
                imgcodecs::IMREAD_COLOR,
            )
            .unwrap_or_else(|e| panic!("{e}"))
        })
        .collect();
    let black =
        Mat::new_rows_cols_with_default(512, 640, CV_8UC3, Scalar::all(0.0)).expect("black");
    let mut noise = black.clone();
    opencv::core::randu(&mut noise, &Scalar::all(0.0), &Scalar::all(255.0)).expect("noise");
    let board = BoardSize {
        columns: 9,
        rows: 6,
    };
    let time = |f: &mut dyn FnMut()| {
        let t = Instant::now();
        f();
        t.elapsed().as_secs_f64() * 1e3
    };
    // Ours as configured (saddle-point detection first), ours with OpenCV's
    // sector-based detector alone (the previous pipeline, the baseline of this run),
    // and OpenCV's default call.
    let variants = [
        FrameConfig::default(),
        FrameConfig {
            saddle_detection: false,
            ..FrameConfig::default()
        },
    ];
    let processor = |cfg: FrameConfig| {
        FrameProcessor::new(cal.clone(), board, &frames[0], cfg).expect("processor")
    };
    type Row = (&'static str, Vec<(f64, f64)>);
    let mut rows: Vec<Row> = vec![];
    // Detection on every frame (no tracking).
    let mut detected = vec![];
    for cfg in variants {
        let mut p = processor(FrameConfig {
            tracking_rms_px: 0.0,
            ..cfg
        });
        detected.push(stats(
            frames
                .iter()
                .map(|f| {
                    time(&mut || {
                        let _ = std::hint::black_box(p.process(f));
                    })
                })
                .collect(),
        ));
    }
    detected.push(stats(
        frames
            .iter()
            .map(|f| {
                time(&mut || {
                    std::hint::black_box(opencv_default(f));
                })
            })
            .collect(),
    ));
    rows.push(("25 real frames, detected", detected));
    // Tracking: each frame processed twice, the second time tracked.
    let mut tracked = vec![];
    for cfg in variants {
        let mut t = processor(cfg);
        tracked.push(stats(
            frames
                .iter()
                .map(|f| {
                    let _ = t.process(f);
                    time(&mut || {
                        let _ = std::hint::black_box(t.process(f));
                    })
                })
                .collect(),
        ));
    }
    tracked.push((f64::NAN, f64::NAN));
    rows.push(("25 real frames, tracked", tracked));
    let gray_black =
        Mat::new_rows_cols_with_default(512, 640, CV_8UC1, Scalar::all(0.0)).expect("black");
    let mut gray_noise = gray_black.clone();
    opencv::core::randu(&mut gray_noise, &Scalar::all(0.0), &Scalar::all(255.0)).expect("noise");
    for (name, frame) in [
        ("black frame (5 runs)", &black),
        ("uniform noise frame, RGB (5 runs)", &noise),
        ("uniform noise frame, gray (5 runs)", &gray_noise),
    ] {
        let mut row = vec![];
        for cfg in variants {
            let mut q = processor(cfg);
            row.push(stats(
                (0..5)
                    .map(|_| {
                        time(&mut || {
                            let _ = std::hint::black_box(q.process(frame));
                        })
                    })
                    .collect(),
            ));
        }
        row.push(stats(
            (0..5)
                .map(|_| {
                    time(&mut || {
                        std::hint::black_box(opencv_default(frame));
                    })
                })
                .collect(),
        ));
        rows.push((name, row));
    }
    // A stream: each real frame held for 10 frames (slow motion: tracking), a black
    // frame (occlusion) after every fifth real frame, then re-acquisition.
    let stream: Vec<&Mat> = frames
        .iter()
        .enumerate()
        .flat_map(|(i, f)| {
            let occlusion = (i % 5 == 4).then_some(&black);
            std::iter::repeat_n(f, 10).chain(occlusion)
        })
        .collect();
    let mut row = vec![];
    for cfg in variants {
        let mut s = processor(cfg);
        row.push(stats(
            stream
                .iter()
                .map(|f| {
                    time(&mut || {
                        let _ = std::hint::black_box(s.process(f));
                    })
                })
                .collect(),
        ));
    }
    row.push(stats(
        stream
            .iter()
            .map(|f| {
                time(&mut || {
                    std::hint::black_box(opencv_default(f));
                })
            })
            .collect(),
    ));
    rows.push(("stream of 255 frames (tracking, occlusions)", row));
    println!("| frames | ours, median / p99 (ms) | ours with OpenCV's sector-based detector only | OpenCV default | ours / sector-based only, p99 |\n|---|---|---|---|---|");
    for (name, r) in rows {
        let cell = |(m, p): (f64, f64)| {
            if m.is_nan() {
                "-".to_string()
            } else {
                format!("{m:.1} / {p:.1}")
            }
        };
        println!(
            "| {name} | {} | {} | {} | {:.2} |",
            cell(r[0]),
            cell(r[1]),
            cell(r[2]),
            r[0].1 / r[1].1
        );
    }
}
