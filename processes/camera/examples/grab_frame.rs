//! Saves the newest camera frame of a running pipeline as a PNG, with the drive's true
//! pose at that moment: for checking what vision sees.
//!
//! `cargo run --release -p vs-camera --example grab_frame -- PREFIX OUT.png`

use iceoryx2::prelude::*;
use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use std::time::{Duration, Instant};
use vs_ipc_types::services::{config_with_prefix, open_drive_state, open_image_frames};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [prefix, out] = args.as_slice() else {
        eprintln!("usage: grab_frame PREFIX OUT.png");
        std::process::exit(2);
    };
    let node = NodeBuilder::new()
        .config(&config_with_prefix(prefix).expect("prefix"))
        .create::<ipc::Service>()
        .expect("node");
    let frames = open_image_frames(&node)
        .expect("frames")
        .subscriber_builder()
        .create()
        .expect("subscribe");
    let states = open_drive_state(&node)
        .expect("states")
        .subscriber_builder()
        .create()
        .expect("subscribe");
    let until = Instant::now() + Duration::from_secs(5);
    while Instant::now() < until {
        if let Some(f) = frames.receive().expect("receive") {
            let mut pose = None;
            while let Some(s) = states.receive().expect("receive") {
                pose = Some(s.true_pose);
            }
            let (w, h) = (f.width_px as usize, f.height_px as usize);
            let rgb = Mat::from_slice(&f.pixels[..3 * w * h])
                .expect("mat")
                .reshape(3, h as i32)
                .expect("reshape")
                .try_clone()
                .expect("clone");
            let mut bgr = Mat::default();
            opencv::imgproc::cvt_color(&rgb, &mut bgr, opencv::imgproc::COLOR_RGB2BGR, 0)
                .expect("convert");
            opencv::imgcodecs::imwrite(out, &bgr, &Vector::new()).expect("write");
            println!("frame {} saved; drive pose {pose:?}", f.header.sequence);
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    eprintln!("no frame within 5 s");
    std::process::exit(1);
}
