//! The pipeline's messages as Foxglove reads them, one encoding for the recording
//! (`--record`, MCAP) and the live view (`--live`, WebSocket): a topic per stage, JSON
//! with a JSON schema each, and the camera frames as `foxglove.CompressedImage` (JSON,
//! the image base64 in `data`).

use anyhow::{Context, Result};
use base64::Engine;
use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use vs_ipc_types::{DriveState, EpipoleMeasurement, ImageFrame, PixelFormat, VelocityCommand};

/// JPEG quality of recorded frames.
pub const JPEG_QUALITY: i32 = 95;

/// zlib level of PNG-recorded frames: the fastest (the noise does not compress
/// further at higher levels, and the supervisor encodes every frame).
pub const PNG_COMPRESSION: i32 = 1;

/// How frames are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ImageEncoding {
    /// Lossy, small: for looking at runs.
    #[default]
    Jpeg,
    /// Lossless: for replays that must reproduce the run exactly.
    Png,
}

/// Topics, one per stage: the frames, the measurements (epipoles, `D`, the method),
/// the commands (with the step), the drive state (with the pose).
pub const TOPICS: [&str; 4] = [
    "/camera/image",
    "/vision/epipoles",
    "/control/velocity",
    "/drive/state",
];

/// The live view's extra topic: each frame's latency per stage, ms.
pub const LATENCY_TOPIC: &str = "/pipeline/latency";

/// Foxglove's `CompressedImage` as a JSON schema.
const COMPRESSED_IMAGE_SCHEMA: &str = r#"{"title":"foxglove.CompressedImage","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}}},"frame_id":{"type":"string"},"data":{"type":"string","contentEncoding":"base64"},"format":{"type":"string"}}}"#;

/// A JSON schema with the property types of `sample` (objects recursively, arrays by
/// their first element).
pub fn schema_of(title: Option<&str>, sample: &serde_json::Value) -> serde_json::Value {
    use serde_json::{json, Value};
    let mut s = match sample {
        Value::Null => json!({}),
        Value::Bool(_) => json!({"type": "boolean"}),
        Value::Number(n) if n.is_f64() => json!({"type": "number"}),
        Value::Number(_) => json!({"type": "integer"}),
        Value::String(_) => json!({"type": "string"}),
        Value::Array(a) => {
            json!({"type": "array", "items": a.first().map_or(json!({}), |x| schema_of(None, x))})
        }
        Value::Object(o) => {
            json!({"type": "object", "properties": o.iter().map(|(k, v)| (k.clone(), schema_of(None, v))).collect::<serde_json::Map<_, _>>()})
        }
    };
    if let (Some(t), Value::Object(m)) = (title, &mut s) {
        m.insert("title".into(), json!(t));
    }
    s
}

/// A topic with its schema.
pub struct TopicSchema {
    /// The topic.
    pub topic: &'static str,
    /// The schema's name.
    pub schema_name: &'static str,
    /// The JSON schema.
    pub schema: Vec<u8>,
}

/// The schemas of [`TOPICS`], in their order.
pub fn message_schemas() -> Result<[TopicSchema; 4]> {
    let schema = |title, sample: serde_json::Value| -> Result<Vec<u8>> {
        Ok(serde_json::to_vec(&schema_of(Some(title), &sample))?)
    };
    Ok([
        TopicSchema {
            topic: TOPICS[0],
            schema_name: "foxglove.CompressedImage",
            schema: COMPRESSED_IMAGE_SCHEMA.as_bytes().to_vec(),
        },
        TopicSchema {
            topic: TOPICS[1],
            schema_name: "vs.EpipoleMeasurement",
            schema: schema(
                "vs.EpipoleMeasurement",
                serde_json::to_value(EpipoleMeasurement::default())?,
            )?,
        },
        TopicSchema {
            topic: TOPICS[2],
            schema_name: "vs.VelocityCommand",
            schema: schema(
                "vs.VelocityCommand",
                serde_json::to_value(VelocityCommand::default())?,
            )?,
        },
        TopicSchema {
            topic: TOPICS[3],
            schema_name: "vs.DriveState",
            schema: schema(
                "vs.DriveState",
                serde_json::to_value(DriveState::default())?,
            )?,
        },
    ])
}

/// The schema of [`LATENCY_TOPIC`]: a number per stage of `crate::latency::STAGES`.
pub fn latency_schema() -> TopicSchema {
    let sample: serde_json::Map<String, serde_json::Value> = crate::latency::STAGES
        .iter()
        .map(|s| (format!("{}_ms", s.name), serde_json::json!(0.5)))
        .collect();
    TopicSchema {
        topic: LATENCY_TOPIC,
        schema_name: "vs.FrameLatency",
        schema: serde_json::to_vec(&schema_of(
            Some("vs.FrameLatency"),
            &serde_json::Value::Object(sample),
        ))
        .expect("a JSON value encodes"),
    }
}

/// One frame's latency per stage (ms, in `crate::latency::STAGES`' order) as its JSON message.
pub fn latency_json(stage_ms: &[f64]) -> Vec<u8> {
    let m: serde_json::Map<String, serde_json::Value> = crate::latency::STAGES
        .iter()
        .zip(stage_ms)
        .map(|(s, ms)| (format!("{}_ms", s.name), serde_json::json!(ms)))
        .collect();
    serde_json::to_vec(&m).expect("a JSON value encodes")
}

/// A camera frame's pixels copied out of shared memory, so that the sample goes back
/// to the pool before the (slow) encoding.
pub struct RawFrame {
    /// The frame's capture stamp.
    pub capture_ns: u64,
    /// Width, pixels.
    pub width_px: u32,
    /// Height, pixels.
    pub height_px: u32,
    /// Layout of `pixels`.
    pub format: PixelFormat,
    /// The pixels in use.
    pub pixels: Vec<u8>,
}

impl RawFrame {
    /// Copies the pixels in use of `frame`; `None` for a frame whose size or format
    /// code is not valid (nothing to encode).
    pub fn copy_of(frame: &ImageFrame) -> Option<Self> {
        if !frame.fits() {
            return None;
        }
        let used = frame.used_bytes().min(frame.pixels.len());
        Some(Self {
            capture_ns: frame.header.stamps.capture_ns,
            width_px: frame.width_px,
            height_px: frame.height_px,
            format: frame.format.get()?,
            pixels: frame.pixels[..used].to_vec(),
        })
    }
}

/// `frame` encoded as JPEG at `jpeg_quality`, or as PNG; with the format's name
/// (`jpeg`, `png`), as both `foxglove.CompressedImage` and `sensor_msgs/CompressedImage`
/// name it.
pub fn encode_image(
    frame: &RawFrame,
    encoding: ImageEncoding,
    jpeg_quality: i32,
) -> Result<(&'static str, Vec<u8>)> {
    let (channels, code) = match frame.format {
        PixelFormat::Rgb8 => (3, Some(opencv::imgproc::COLOR_RGB2BGR)),
        PixelFormat::Gray8 => (1, None),
    };
    let mat = Mat::from_slice(&frame.pixels)?
        .reshape(channels, frame.height_px as i32)?
        .try_clone()?;
    let mat = match code {
        Some(c) => {
            let mut out = Mat::default();
            opencv::imgproc::cvt_color(&mat, &mut out, c, 0)?;
            out
        }
        None => mat,
    };
    debug_assert_eq!(mat.cols(), frame.width_px as i32);
    let (extension, format, params) = match encoding {
        ImageEncoding::Jpeg => (
            ".jpg",
            "jpeg",
            [opencv::imgcodecs::IMWRITE_JPEG_QUALITY, jpeg_quality],
        ),
        ImageEncoding::Png => (
            ".png",
            "png",
            [opencv::imgcodecs::IMWRITE_PNG_COMPRESSION, PNG_COMPRESSION],
        ),
    };
    let mut encoded = Vector::<u8>::new();
    let params: Vector<i32> = params.into_iter().collect();
    opencv::imgcodecs::imencode(extension, &mat, &mut encoded, &params)
        .with_context(|| format!("{format}-encode a frame"))?;
    Ok((format, encoded.to_vec()))
}

/// `frame` as a `foxglove.CompressedImage` JSON message stamped `stamp_ns`: JPEG at
/// `jpeg_quality`, or PNG.
pub fn compressed_image_json_at_quality(
    frame: &RawFrame,
    encoding: ImageEncoding,
    jpeg_quality: i32,
    stamp_ns: u64,
) -> Result<Vec<u8>> {
    let (format, encoded) = encode_image(frame, encoding, jpeg_quality)?;
    let msg = serde_json::json!({
        "timestamp": {"sec": stamp_ns / 1_000_000_000, "nsec": stamp_ns % 1_000_000_000},
        "frame_id": "camera",
        "format": format,
        "data": base64::engine::general_purpose::STANDARD.encode(&encoded),
    });
    Ok(serde_json::to_vec(&msg)?)
}

/// As [`compressed_image_json_at_quality`], at the recording's [`JPEG_QUALITY`].
pub fn compressed_image_json(
    frame: &RawFrame,
    encoding: ImageEncoding,
    stamp_ns: u64,
) -> Result<Vec<u8>> {
    compressed_image_json_at_quality(frame, encoding, JPEG_QUALITY, stamp_ns)
}
