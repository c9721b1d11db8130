//! A `sensor_msgs/CameraInfo` held against the deployment's calibration.
//!
//! Vision measures with the deployment's calibration (`[scene] camera`,
//! `calibration_file`); a camera whose `CameraInfo` says otherwise would be measured
//! with the wrong `K`, and the epipoles (eqs. 4-6 of Li et al. 2014) would be wrong
//! without a sign. So the camera takes `CameraInfo` as a check: a `K` that is
//! singular, a distortion model it does not know, or a size, `K` or distortion that
//! contradicts the deployment is an error naming what differs. `vservo camera-info`
//! takes the calibration from a camera's `CameraInfo` ([`calibration_of`]) into the
//! file that the deployment then names.

use vs_imaging::calibration::CameraCalibration;
use vs_ros2::messages::CameraInfo;

/// Relative difference of a focal length or a principal point that still agrees.
const K_RELATIVE_TOLERANCE: f64 = 0.005;
/// Absolute difference of a distortion coefficient that still agrees.
const DISTORTION_TOLERANCE: f64 = 1e-3;

/// The coefficients of `model` that OpenCV's order gives: `plumb_bob` is
/// (k1 k2 p1 p2 k3), `rational_polynomial` (k1 k2 p1 p2 k3 k4 k5 k6).
fn coefficient_count(model: &str) -> Option<usize> {
    match model {
        "plumb_bob" => Some(5),
        "rational_polynomial" => Some(8),
        _ => None,
    }
}

/// The calibration `info` states, in OpenCV's model; why it cannot be used if it
/// cannot: a `K` that is not finite, singular, with a focal length that is not
/// positive, or not a pinhole matrix (`fx s cx; 0 fy cy; 0 0 1` up to scale), a
/// distortion model other than `plumb_bob` and `rational_polynomial`, or a `D` of
/// another length than the model's (an empty `D`: no distortion).
pub fn calibration_of(info: &CameraInfo) -> Result<CameraCalibration, String> {
    let k = info.k;
    if k.iter().any(|v| !v.is_finite()) {
        return Err(format!("K holds a non-finite value: {k:?}"));
    }
    let det = k[0] * (k[4] * k[8] - k[5] * k[7]) - k[1] * (k[3] * k[8] - k[5] * k[6])
        + k[2] * (k[3] * k[7] - k[4] * k[6]);
    if !(det.abs() > 1e-9) || !(k[0] / k[8] > 0.0) || !(k[4] / k[8] > 0.0) {
        return Err(format!(
            "K is singular or has a focal length that is not positive: {k:?}"
        ));
    }
    if k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 {
        return Err(format!(
            "K is not a pinhole camera matrix (its lower triangle is not zero): {k:?}"
        ));
    }
    let Some(count) = coefficient_count(&info.distortion_model) else {
        return Err(format!(
            "distortion model {:?} is not supported (plumb_bob, rational_polynomial)",
            info.distortion_model
        ));
    };
    if info.d.len() != count && !info.d.is_empty() {
        return Err(format!(
            "{} takes {count} coefficients, D has {}",
            info.distortion_model,
            info.d.len()
        ));
    }
    if let Some(i) = info.d.iter().position(|v| !v.is_finite()) {
        return Err(format!("distortion coefficient {i} is {}", info.d[i]));
    }
    let scale = k[8];
    let mut distortion = info.d.clone();
    distortion.resize(count, 0.0);
    Ok(CameraCalibration {
        k: nalgebra::Matrix3::new(
            k[0] / scale,
            k[1] / scale,
            k[2] / scale,
            0.0,
            k[4] / scale,
            k[5] / scale,
            0.0,
            0.0,
            1.0,
        ),
        distortion,
    })
}

/// Why `info` cannot be used with `calibration` for images of `size` (w, h): it
/// cannot be used at all ([`calibration_of`]), or its size, `K` or distortion
/// contradicts `calibration`'s.
pub fn check(
    info: &CameraInfo,
    calibration: &CameraCalibration,
    size: (u32, u32),
) -> Result<(), String> {
    let stated = calibration_of(info)?;
    if (info.width, info.height) != size {
        return Err(format!(
            "it calibrates {}x{} images, the deployment's camera is {}x{}",
            info.width, info.height, size.0, size.1
        ));
    }
    let (k, count) = (&stated.k, stated.distortion.len());
    let ours = &calibration.k;
    for (name, theirs, mine) in [
        ("fx", k[(0, 0)], ours[(0, 0)]),
        ("fy", k[(1, 1)], ours[(1, 1)]),
        ("cx", k[(0, 2)], ours[(0, 2)]),
        ("cy", k[(1, 2)], ours[(1, 2)]),
    ] {
        if (theirs - mine).abs() > K_RELATIVE_TOLERANCE * mine.abs().max(1.0) {
            return Err(format!(
                "K's {name} is {theirs} px, the deployment's calibration has {mine} px"
            ));
        }
    }
    for i in 0..count.max(calibration.distortion.len()) {
        let theirs = stated.distortion.get(i).copied().unwrap_or(0.0);
        let mine = calibration.distortion.get(i).copied().unwrap_or(0.0);
        if (theirs - mine).abs() > DISTORTION_TOLERANCE {
            return Err(format!(
                "distortion coefficient {i} is {theirs}, the deployment's calibration has {mine}"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    fn calibration() -> CameraCalibration {
        CameraCalibration {
            k: Matrix3::new(525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0),
            distortion: vec![0.1, -0.2, 0.0, 0.0, 0.0],
        }
    }

    fn info() -> CameraInfo {
        CameraInfo {
            width: 640,
            height: 480,
            distortion_model: "plumb_bob".into(),
            d: vec![0.1, -0.2, 0.0, 0.0, 0.0],
            k: [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0],
            ..Default::default()
        }
    }

    #[test]
    fn an_agreeing_camera_info_passes_in_either_model() {
        check(&info(), &calibration(), (640, 480)).unwrap();
        let mut rational = info();
        rational.distortion_model = "rational_polynomial".into();
        rational.d = vec![0.1, -0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        check(&rational, &calibration(), (640, 480)).unwrap();
    }

    #[test]
    fn the_calibration_of_a_camera_info_is_its_k_normalised_and_its_d_in_opencv_order() {
        let mut i = info();
        i.k.iter_mut().for_each(|v| *v *= 2.0);
        i.d.clear();
        let cal = calibration_of(&i).unwrap();
        assert_eq!(cal.k, calibration().k);
        assert_eq!(cal.distortion, vec![0.0; 5], "no D: no distortion");
        let mut r = info();
        r.distortion_model = "rational_polynomial".into();
        r.d = (1..=8).map(f64::from).collect();
        assert_eq!(calibration_of(&r).unwrap().distortion, r.d);
    }

    #[test]
    fn each_contradiction_is_named() {
        type Contradiction = (fn(&mut CameraInfo), &'static str);
        let cases: [Contradiction; 6] = [
            (|i| i.k = [0.0; 9], "singular"),
            (|i| i.k[0] = f64::NAN, "non-finite"),
            (|i| i.width = 1280, "1280x480"),
            (|i| i.distortion_model = "equidistant".into(), "equidistant"),
            (|i| i.k[0] = 600.0, "fx is 600"),
            (|i| i.d[0] = 0.3, "coefficient 0 is 0.3"),
        ];
        // `calibration_of` too, for the ones it checks.
        assert!(calibration_of(&{
            let mut i = info();
            i.k[3] = 1.0;
            i
        })
        .unwrap_err()
        .contains("lower triangle"));
        for (edit, expected) in cases {
            let mut i = info();
            edit(&mut i);
            let err = check(&i, &calibration(), (640, 480)).unwrap_err();
            assert!(err.contains(expected), "{err} (expected {expected:?})");
        }
    }
}
