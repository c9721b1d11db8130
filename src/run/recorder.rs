//! `vservo run --record FILE.mcap`: every stage's messages in one MCAP file that
//! Foxglove opens. The camera frames go in as `foxglove.CompressedImage`, JPEG at
//! quality [`JPEG_QUALITY`] or PNG ([`ImageEncoding`]); the other messages as JSON
//! with a JSON schema each.
//!
//! Why JPEG by default: with the camera's pixel noise PNG hardly compresses (docs/RESULTS.md,
//! "Recording": about ten times the size). JPEG is lossy, so vision on the replayed
//! frames departs slightly from the live run; PNG is lossless, and `vservo replay`
//! then reproduces every measurement and command bit for bit.

use anyhow::{Context, Result};
use base64::Engine;
use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use vs_ipc_types::{DriveState, EpipoleMeasurement, ImageFrame, PixelFormat, VelocityCommand};

/// JPEG quality of recorded frames.
pub const JPEG_QUALITY: i32 = 95;

/// zlib level of PNG-recorded frames: the fastest (the noise does not compress
/// further at higher levels, and the supervisor encodes every frame).
pub const PNG_COMPRESSION: i32 = 1;

/// How recorded frames are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ImageEncoding {
    /// Lossy, small: for looking at runs.
    #[default]
    Jpeg,
    /// Lossless: for replays that must reproduce the run exactly.
    Png,
}

/// Topics, one per stage.
pub const TOPICS: [&str; 4] = [
    "/camera/image",
    "/vision/epipoles",
    "/control/velocity",
    "/drive/state",
];

/// Foxglove's `CompressedImage` as a JSON schema.
const COMPRESSED_IMAGE_SCHEMA: &str = r#"{"title":"foxglove.CompressedImage","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}}},"frame_id":{"type":"string"},"data":{"type":"string","contentEncoding":"base64"},"format":{"type":"string"}}}"#;

/// A JSON schema with the property types of `sample` (objects recursively, arrays by
/// their first element).
fn schema_of(title: Option<&str>, sample: &serde_json::Value) -> serde_json::Value {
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

type McapWriter = mcap::Writer<BufWriter<File>>;

/// Discards a writer whose output failed, without running its `Drop`: `mcap` 0.24's
/// `Drop` finishes the file, and after a failed write (a full disk) that panics
/// ("self.writer should never be None"). The file stays as written so far; the error
/// that caused this is what the caller reports.
fn abandon(writer: McapWriter) {
    std::mem::forget(writer);
}

/// The recorder.
pub struct Recorder {
    /// `None` once a write failed (see [`abandon`]).
    writer: Option<McapWriter>,
    encoding: ImageEncoding,
    channels: [u16; 4],
    sequences: [u32; 4],
}

impl Recorder {
    /// Creates `path` with one channel per stage.
    pub fn create(path: &Path, encoding: ImageEncoding) -> Result<Self> {
        let file = File::create(path).with_context(|| format!("create {}", path.display()))?;
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .create(BufWriter::new(file))
            .context("start the MCAP file")?;
        match Self::add_channels(&mut writer) {
            Ok(channels) => Ok(Self {
                writer: Some(writer),
                encoding,
                channels,
                sequences: [0; 4],
            }),
            Err(e) => {
                abandon(writer);
                Err(e.context(format!("start the recording {}", path.display())))
            }
        }
    }

    fn add_channels(writer: &mut McapWriter) -> Result<[u16; 4]> {
        let image = writer.add_schema(
            "foxglove.CompressedImage",
            "jsonschema",
            COMPRESSED_IMAGE_SCHEMA.as_bytes(),
        )?;
        let samples: [(&str, serde_json::Value); 3] = [
            (
                "vs.EpipoleMeasurement",
                serde_json::to_value(EpipoleMeasurement::default())?,
            ),
            (
                "vs.VelocityCommand",
                serde_json::to_value(VelocityCommand::default())?,
            ),
            (
                "vs.DriveState",
                serde_json::to_value(DriveState::default())?,
            ),
        ];
        let mut channels = [0u16; 4];
        channels[0] = writer.add_channel(image, TOPICS[0], "json", &BTreeMap::new())?;
        for (i, (name, sample)) in samples.iter().enumerate() {
            let schema = serde_json::to_vec(&schema_of(Some(name), sample))?;
            let id = writer.add_schema(name, "jsonschema", &schema)?;
            channels[i + 1] = writer.add_channel(id, TOPICS[i + 1], "json", &BTreeMap::new())?;
        }
        Ok(channels)
    }

    fn write(
        &mut self,
        index: usize,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<()> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[index],
            sequence: self.sequences[index],
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.sequences[index] = self.sequences[index].wrapping_add(1);
        let writer = self
            .writer
            .as_mut()
            .context("the recording failed earlier")?;
        if let Err(e) = writer.write_to_known_channel(&header, data) {
            if let Some(w) = self.writer.take() {
                abandon(w);
            }
            return Err(anyhow::Error::new(e).context("write to the MCAP file"));
        }
        Ok(())
    }

    fn write_json<T: Serialize>(
        &mut self,
        index: usize,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &T,
    ) -> Result<()> {
        let data = serde_json::to_vec(msg)?;
        self.write(index, log_time_ns, publish_time_ns, &data)
    }

    /// A camera frame, encoded as asked.
    pub fn frame(&mut self, frame: &RawFrame, log_time_ns: u64) -> Result<()> {
        let (w, h) = (frame.width_px as i32, frame.height_px as i32);
        let (channels, code) = match frame.format {
            PixelFormat::Rgb8 => (3, Some(opencv::imgproc::COLOR_RGB2BGR)),
            PixelFormat::Gray8 => (1, None),
        };
        let mat = Mat::from_slice(&frame.pixels)?
            .reshape(channels, h)?
            .try_clone()?;
        let mat = match code {
            Some(c) => {
                let mut out = Mat::default();
                opencv::imgproc::cvt_color(&mat, &mut out, c, 0)?;
                out
            }
            None => mat,
        };
        debug_assert_eq!(mat.cols(), w);
        let (extension, format, params) = match self.encoding {
            ImageEncoding::Jpeg => (
                ".jpg",
                "jpeg",
                [opencv::imgcodecs::IMWRITE_JPEG_QUALITY, JPEG_QUALITY],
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
        let t = frame.capture_ns;
        let msg = serde_json::json!({
            "timestamp": {"sec": t / 1_000_000_000, "nsec": t % 1_000_000_000},
            "frame_id": "camera",
            "format": format,
            "data": base64::engine::general_purpose::STANDARD.encode(encoded.as_slice()),
        });
        self.write_json(0, log_time_ns, t, &msg)
    }

    /// A measurement.
    pub fn measurement(&mut self, m: &EpipoleMeasurement, log_time_ns: u64) -> Result<()> {
        self.write_json(1, log_time_ns, m.header.stamps.vision_out_ns, m)
    }

    /// A command.
    pub fn command(&mut self, c: &VelocityCommand, log_time_ns: u64) -> Result<()> {
        self.write_json(2, log_time_ns, c.header.stamps.control_out_ns, c)
    }

    /// A drive state.
    pub fn state(&mut self, s: &DriveState, log_time_ns: u64) -> Result<()> {
        self.write_json(3, log_time_ns, log_time_ns, s)
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<()> {
        let mut writer = self.writer.take().context("the recording failed earlier")?;
        match writer.finish() {
            Ok(_) => Ok(()),
            Err(e) => {
                abandon(writer);
                Err(anyhow::Error::new(e).context("finish the MCAP file"))
            }
        }
    }
}
