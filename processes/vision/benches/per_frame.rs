//! Per-frame latency on real 640x512 frames and on frames without a board: ours
//! (detection, and tracking) beside OpenCV's default `findChessboardCorners` +
//! `cornerSubPix` on the same frames, single-threaded. Median and p99 in ms.
//!
//! `cargo bench -p vs-vision --bench per_frame`

use opencv::core::{Mat, Point2f, Scalar, Size, Vector, CV_8UC3};
use opencv::{calib3d, imgcodecs, imgproc};
use std::time::Instant;
use vs_vision::calibration::read_intrinsics;
use vs_vision::chessboard::BoardSize;
use vs_vision::frame::{FrameConfig, FrameProcessor};

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let p = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (p(0.5), p(0.99))
}

fn opencv_default(img: &Mat) -> bool {
    let mut gray = Mat::default();
    imgproc::cvt_color(img, &mut gray, imgproc::COLOR_BGR2GRAY, 0).expect("gray");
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
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/stereo-chessboard");
    let cal = read_intrinsics(&dir.join("intrinsics.yml"), 1).expect("calibration");
    let frames: Vec<Mat> = (1..=25)
        .map(|i| {
            imgcodecs::imread(
                dir.join(format!("left{i:02}.jpg"))
                    .display()
                    .to_string()
                    .as_str(),
                imgcodecs::IMREAD_COLOR,
            )
            .expect("image")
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
    let mut rows = vec![];
    // Detection on every frame (no tracking), ours and OpenCV's.
    let mut p = FrameProcessor::new(
        cal.clone(),
        board,
        &frames[0],
        FrameConfig {
            tracking_rms_px: 0.0,
            ..FrameConfig::default()
        },
    )
    .expect("processor");
    let ours: Vec<f64> = frames
        .iter()
        .map(|f| {
            time(&mut || {
                let _ = std::hint::black_box(p.process(f));
            })
        })
        .collect();
    let cv: Vec<f64> = frames
        .iter()
        .map(|f| {
            time(&mut || {
                std::hint::black_box(opencv_default(f));
            })
        })
        .collect();
    rows.push(("25 real frames, detected", stats(ours), stats(cv)));
    // Tracking: each frame processed twice, the second time tracked.
    let mut t = FrameProcessor::new(cal.clone(), board, &frames[0], FrameConfig::default())
        .expect("processor");
    let tracked: Vec<f64> = frames
        .iter()
        .map(|f| {
            let _ = t.process(f);
            time(&mut || {
                let _ = std::hint::black_box(t.process(f));
            })
        })
        .collect();
    rows.push((
        "25 real frames, tracked",
        stats(tracked),
        (f64::NAN, f64::NAN),
    ));
    for (name, frame) in [
        ("black frame (5 runs)", &black),
        ("uniform noise frame (5 runs)", &noise),
    ] {
        let mut q = FrameProcessor::new(cal.clone(), board, &frames[0], FrameConfig::default())
            .expect("processor");
        let ours: Vec<f64> = (0..5)
            .map(|_| {
                time(&mut || {
                    let _ = std::hint::black_box(q.process(frame));
                })
            })
            .collect();
        let cv: Vec<f64> = (0..5)
            .map(|_| {
                time(&mut || {
                    std::hint::black_box(opencv_default(frame));
                })
            })
            .collect();
        rows.push((name, stats(ours), stats(cv)));
    }
    // A stream: each real frame held for 10 frames (slow motion: tracking), a black
    // frame (occlusion) after every fifth real frame, then re-acquisition.
    let mut s = FrameProcessor::new(cal.clone(), board, &frames[0], FrameConfig::default())
        .expect("processor");
    let mut stream_ours = vec![];
    let mut stream_cv = vec![];
    for (i, f) in frames.iter().enumerate() {
        for _ in 0..10 {
            stream_ours.push(time(&mut || {
                let _ = std::hint::black_box(s.process(f));
            }));
            stream_cv.push(time(&mut || {
                std::hint::black_box(opencv_default(f));
            }));
        }
        if i % 5 == 4 {
            stream_ours.push(time(&mut || {
                let _ = std::hint::black_box(s.process(&black));
            }));
            stream_cv.push(time(&mut || {
                std::hint::black_box(opencv_default(&black));
            }));
        }
    }
    rows.push((
        "stream of 255 frames (tracking, occlusions)",
        stats(stream_ours),
        stats(stream_cv),
    ));
    println!(
        "| frames | ours median / p99 (ms) | OpenCV default median / p99 (ms) |\n|---|---|---|"
    );
    for (name, (om, op), (cm, cp)) in rows {
        println!("| {name} | {om:.1} / {op:.1} | {cm:.1} / {cp:.1} |");
    }
}
