//! `sensor_msgs`: `Image`, `CompressedImage`, `CameraInfo`.

use super::{ros_message, Header};
use serde::{Deserialize, Serialize};

/// `sensor_msgs/Image`: raw pixels.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// Capture stamp and the camera's optical frame.
    pub header: Header,
    /// Rows, pixels.
    pub height: u32,
    /// Columns, pixels.
    pub width: u32,
    /// `rgb8`, `bgr8`, `mono8`, ... (`sensor_msgs/image_encodings.hpp`).
    pub encoding: String,
    /// Whether multi-byte pixels are big-endian.
    pub is_bigendian: u8,
    /// Bytes of one row.
    pub step: u32,
    /// `step * height` bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}
ros_message!(Image, "sensor_msgs", "Image");

/// `sensor_msgs/CompressedImage`: one encoded image, as `image_transport`'s
/// `compressed` plug-in publishes it on `<image>/compressed`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Capture stamp and the camera's optical frame.
    pub header: Header,
    /// `jpeg` or `png`; `image_transport` writes `"bgr8; jpeg compressed bgr8"`.
    pub format: String,
    /// The encoded bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}
ros_message!(CompressedImage, "sensor_msgs", "CompressedImage");

/// `sensor_msgs/RegionOfInterest`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegionOfInterest {
    /// Leftmost column, pixels.
    pub x_offset: u32,
    /// Top row, pixels.
    pub y_offset: u32,
    /// Rows, pixels.
    pub height: u32,
    /// Columns, pixels.
    pub width: u32,
    /// Whether the region is rectified.
    pub do_rectify: bool,
}

/// `sensor_msgs/CameraInfo`: the calibration of the images on the sibling topic.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    /// Stamp and frame, as the images'.
    pub header: Header,
    /// Rows of the calibrated image, pixels.
    pub height: u32,
    /// Columns of the calibrated image, pixels.
    pub width: u32,
    /// `plumb_bob` (k1 k2 p1 p2 k3) or `rational_polynomial` (k1 k2 p1 p2 k3 k4 k5 k6).
    pub distortion_model: String,
    /// The distortion coefficients of `distortion_model`.
    pub d: Vec<f64>,
    /// Intrinsics, row-major 3x3: `fx 0 cx; 0 fy cy; 0 0 1`.
    pub k: [f64; 9],
    /// Rectification rotation, row-major 3x3.
    pub r: [f64; 9],
    /// Projection, row-major 3x4.
    pub p: [f64; 12],
    /// Horizontal binning.
    pub binning_x: u32,
    /// Vertical binning.
    pub binning_y: u32,
    /// The region the images are of.
    pub roi: RegionOfInterest,
}
ros_message!(CameraInfo, "sensor_msgs", "CameraInfo");
