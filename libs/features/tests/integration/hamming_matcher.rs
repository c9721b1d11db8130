//! The one-sweep Hamming matcher against OpenCV's `BFMatcher` asked twice (forward
//! `knnMatch` with k = 2 for the ratio test, backward with k = 1 for the mutual
//! check), on ORB features of real photographs: the same matches, pair for pair.

use opencv::core::{DMatch, KeyPoint, Mat, Vector, NORM_HAMMING};
use opencv::features2d::{BFMatcher, ORB};
use opencv::imgcodecs::IMREAD_GRAYSCALE;
use opencv::prelude::*;
use vs_features::natural::hamming_matcher::{ratio_mutual_matches, BinaryDescriptors};

fn orb_descriptors(file: &str, features: i32) -> Mat {
    let path = vs_imaging::repo_data::data_dir().join(file);
    let img = vs_imaging::repo_data::read_image(&path, IMREAD_GRAYSCALE).unwrap();
    let mut orb = ORB::create_def().unwrap();
    orb.set_max_features(features).unwrap();
    let mut kp = Vector::<KeyPoint>::new();
    let mut desc = Mat::default();
    orb.detect_and_compute(&img, &Mat::default(), &mut kp, &mut desc, false)
        .unwrap();
    desc
}

/// `(query, train)` pairs by OpenCV: ratio on the forward k = 2, mutual on the
/// backward k = 1.
fn opencv_matches(query: &Mat, train: &Mat, ratio: f32) -> Vec<(usize, usize)> {
    let matcher = BFMatcher::new(NORM_HAMMING, false).unwrap();
    let mut forward = Vector::<Vector<DMatch>>::new();
    matcher
        .knn_train_match(query, train, &mut forward, 2, &Mat::default(), false)
        .unwrap();
    let mut backward = Vector::<Vector<DMatch>>::new();
    matcher
        .knn_train_match(train, query, &mut backward, 1, &Mat::default(), false)
        .unwrap();
    let mut out = vec![];
    for m in forward.iter() {
        let best = m.get(0).unwrap();
        if m.get(1).is_ok_and(|s| best.distance >= ratio * s.distance) {
            continue;
        }
        let back = backward
            .get(best.train_idx as usize)
            .unwrap()
            .get(0)
            .unwrap();
        if back.train_idx == best.query_idx {
            out.push((best.query_idx as usize, best.train_idx as usize));
        }
    }
    out
}

#[test]
fn the_one_sweep_matcher_keeps_the_same_matches_as_opencvs_bf_matcher() {
    for (a, b) in [
        ("middlebury-aloe/left.jpg", "middlebury-aloe/right.jpg"),
        ("opencv-facades/leuvenA.jpg", "opencv-facades/building.jpg"),
        (
            "middlebury-motorcycle/left.png",
            "middlebury-motorcycle/right.png",
        ),
    ] {
        let (q, t) = (orb_descriptors(a, 1500), orb_descriptors(b, 1500));
        let expected = opencv_matches(&q, &t, 0.8);
        let ours: Vec<(usize, usize)> = ratio_mutual_matches(
            &BinaryDescriptors::from_mat(&q).unwrap(),
            &BinaryDescriptors::from_mat(&t).unwrap(),
            0.8,
        )
        .iter()
        .map(|m| (m.query, m.train))
        .collect();
        assert!(expected.len() > 20, "{a}: {} matches", expected.len());
        assert_eq!(ours, expected, "{a} against {b}");
    }
}
