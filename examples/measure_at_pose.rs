//! Renders a deployment's photo scene (`[scene] photos`) at one pose, four times with
//! the camera's noise, and measures each frame as the vision process does on the
//! natural path (`EpipolarFrames::natural`, a fresh measurer): the model, heading and
//! epipoles against the truth. What `docs/RESULTS.md` quotes for single poses on the
//! photographs.
//!
//! `cargo run --release --example measure_at_pose -- CONFIG X Y THETA_OVER_PI`

use vs_camera::CameraFile;
use vs_estimators::epipolar_measurement::EpipolarConfig;
use vs_features::epipolar_frame::EpipolarFrames;
use vs_geometry::{epipoles, Pose2, DESIRED_POSE};
use vs_imaging::calibration::CameraCalibration;
use vs_imaging::sensor::PixelNoise;
use vs_imaging::SimView;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: measure_at_pose CONFIG X Y THETA_OVER_PI";
    let [config, x, y, theta] = args.as_slice() else {
        panic!("{usage}");
    };
    let num = |s: &String| s.parse::<f64>().expect(usage);
    let file: CameraFile =
        vs_deployment::load(std::path::Path::new(config)).expect("a valid deployment file");
    let s = &file.scene;
    assert!(s.photos.is_some(), "{config} has no [scene] photos");
    let view = SimView::new(s.camera, s.target, s.markers.as_ref(), s.photos.as_ref()).unwrap();
    let cfg = EpipolarConfig {
        focal_length_m: s.camera.focal_length_m,
        ..EpipolarConfig::default()
    };
    let desired = view.render_gray_mat(&DESIRED_POSE, None).unwrap();
    let cal = CameraCalibration::ideal(&s.camera);
    let mut frames = EpipolarFrames::natural(cal, &desired, cfg).expect("a textured desired view");
    let mut noise = PixelNoise::new(file.section.noise_std_gray, 1);
    let pose = Pose2::new(num(x), num(y), num(theta) * std::f64::consts::PI);
    let truth = epipoles::by_projection(&pose, s.camera.focal_length_m).ok();
    println!(
        "truth: heading {:+.3} deg, e_au {}, e_du {} m",
        pose.heading_error_rad().to_degrees(),
        truth.map_or("-".into(), |t| format!("{:+.4}", t.e_au_m)),
        truth.map_or("-".into(), |t| format!("{:+.4}", t.e_du_m)),
    );
    let m = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:+.4}"));
    for _ in 0..4 {
        let img = view.render_gray_mat(&pose, noise.as_mut()).unwrap();
        match frames.process(&img) {
            Ok(f) => {
                let e = &f.epipolar;
                println!(
                    "{:?}: heading {:+.3} deg, e_au {}, e_du {} m, {} inliers of {}, rms {:.3} px",
                    e.model,
                    e.heading_error_rad.to_degrees(),
                    m(e.e_au_m),
                    m(e.e_du_m),
                    e.inliers,
                    e.inlier_mask.len(),
                    e.rms_px
                );
            }
            Err(reason) => println!("no measurement: {reason}"),
        }
    }
}
