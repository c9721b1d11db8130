//! `vservo run --record FILE.mcap`: every stage's messages in one MCAP file, in one
//! of two forms ([`RecordFormat`]):
//! - `foxglove` (the default): the camera frames as `foxglove.CompressedImage`, the
//!   other messages as JSON with a JSON schema each;
//! - `ros2`: every channel CDR with a ROS 2 message definition
//!   ([`crate::ros2_recording`]), as `ros2 bag record` writes MCAP.
//!
//! `vservo report` and `vservo replay` read both. Frames are JPEG at quality
//! [`super::foxglove_messages::JPEG_QUALITY`] or PNG ([`ImageEncoding`]). Why JPEG by
//! default: with the camera's pixel noise PNG hardly compresses (docs/RESULTS.md,
//! "Recording": about ten times the size). JPEG is lossy, so vision on the replayed
//! frames departs slightly from the live run; PNG is lossless, and `vservo replay`
//! then reproduces every measurement and command bit for bit.

use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use vs_ipc_types::{DriveState, EpipoleMeasurement, VelocityCommand};

use super::foxglove_messages::{compressed_image_json, encode_image, message_schemas};
pub use super::foxglove_messages::{ImageEncoding, RawFrame, TOPICS};
use crate::ros2_recording::{self as ros2, cdr, definitions, robot_messages, vservo_msgs};

type McapWriter = mcap::Writer<BufWriter<File>>;

/// The form of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum RecordFormat {
    /// JSON with JSON schemas, and `foxglove.CompressedImage` frames.
    #[default]
    Foxglove,
    /// CDR with ROS 2 message definitions (`ros2msg`), as `ros2 bag record` writes.
    Ros2,
}

/// The channels common to both forms, by index: the frames, the measurements, the
/// commands, the drive states ([`TOPICS`], and the first four of
/// [`ros2::CHANNELS`]).
const FRAME: usize = 0;
const MEASUREMENT: usize = 1;
const COMMAND: usize = 2;
const STATE: usize = 3;
/// The ROS 2 form's channels beyond them, indices into [`ros2::CHANNELS`].
const CMD_VEL: usize = 4;
const ODOM: usize = 5;
const TF: usize = 6;
const PATH: usize = 7;

/// Discards a writer whose output failed, without running its `Drop`: `mcap`'s `Drop`
/// finishes the file, and after a failed write (a full disk) 0.24's panicked ("self.writer
/// should never be None"); 0.26's tries the finish again on the failed file. The file
/// stays as written so far; the error that caused this is what the caller reports.
fn abandon(writer: McapWriter) {
    std::mem::forget(writer);
}

/// A frame as the message of `format`'s frame channel, stamped at its capture.
pub fn frame_message(
    frame: &RawFrame,
    encoding: ImageEncoding,
    format: RecordFormat,
) -> Result<Vec<u8>> {
    match format {
        RecordFormat::Foxglove => compressed_image_json(frame, encoding, frame.capture_ns),
        RecordFormat::Ros2 => {
            let (name, data) =
                encode_image(frame, encoding, super::foxglove_messages::JPEG_QUALITY)?;
            cdr::encode(&robot_messages::compressed_image(
                data,
                name,
                frame.capture_ns,
            ))
        }
    }
}

/// The recorder.
pub struct Recorder {
    /// `None` once a write failed (see [`abandon`]).
    writer: Option<McapWriter>,
    encoding: ImageEncoding,
    format: RecordFormat,
    channels: Vec<u16>,
    sequences: Vec<u32>,
    /// The ROS 2 form's `/path`.
    path: robot_messages::PathSoFar,
    /// The newest log time written, for the last `/path`.
    last_log_ns: u64,
}

impl Recorder {
    /// Creates `path` with the channels of `format`.
    pub fn create(path: &Path, encoding: ImageEncoding, format: RecordFormat) -> Result<Self> {
        let file = crate::private_file::create(path)?;
        let profile = match format {
            RecordFormat::Foxglove => "",
            RecordFormat::Ros2 => "ros2",
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile(profile)
            .create(BufWriter::new(file))
            .context("start the MCAP file")?;
        let channels = match format {
            RecordFormat::Foxglove => Self::add_json_channels(&mut writer),
            RecordFormat::Ros2 => Self::add_ros2_channels(&mut writer),
        };
        match channels {
            Ok(channels) => Ok(Self {
                writer: Some(writer),
                encoding,
                format,
                sequences: vec![0; channels.len()],
                channels,
                path: robot_messages::PathSoFar::default(),
                last_log_ns: 0,
            }),
            Err(e) => {
                abandon(writer);
                Err(e.context(format!("start the recording {}", path.display())))
            }
        }
    }

    fn add_json_channels(writer: &mut McapWriter) -> Result<Vec<u16>> {
        let mut channels = vec![];
        for t in message_schemas()? {
            let id = writer.add_schema(t.schema_name, "jsonschema", &t.schema)?;
            channels.push(writer.add_channel(id, t.topic, "json", &BTreeMap::new())?);
        }
        Ok(channels)
    }

    fn add_ros2_channels(writer: &mut McapWriter) -> Result<Vec<u16>> {
        let mut channels = vec![];
        for c in ros2::CHANNELS {
            let schema = definitions::schema(c.type_name)
                .with_context(|| format!("no definition of {}", c.type_name))?;
            let id = writer.add_schema(
                &definitions::schema_name(c.type_name),
                "ros2msg",
                schema.as_bytes(),
            )?;
            channels.push(writer.add_channel(id, c.topic, "cdr", &BTreeMap::new())?);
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
        self.last_log_ns = self.last_log_ns.max(log_time_ns);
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

    /// How frames are encoded.
    pub fn encoding(&self) -> ImageEncoding {
        self.encoding
    }

    /// The recording's form.
    pub fn format(&self) -> RecordFormat {
        self.format
    }

    /// A camera frame, encoded here (the recorder thread encodes on its pool).
    #[cfg(test)]
    pub fn frame(&mut self, frame: &RawFrame, log_time_ns: u64) -> Result<()> {
        let data = frame_message(frame, self.encoding, self.format)?;
        self.encoded_frame(&data, frame.capture_ns, log_time_ns)
    }

    /// A camera frame already encoded by [`frame_message`] with [`Self::encoding`]
    /// and [`Self::format`].
    pub fn encoded_frame(&mut self, data: &[u8], capture_ns: u64, log_time_ns: u64) -> Result<()> {
        self.write(FRAME, log_time_ns, capture_ns, data)
    }

    /// A measurement.
    pub fn measurement(&mut self, m: &EpipoleMeasurement, log_time_ns: u64) -> Result<()> {
        let data = match self.format {
            RecordFormat::Foxglove => serde_json::to_vec(m)?,
            RecordFormat::Ros2 => cdr::encode(&vservo_msgs::Measurement::from(m))?,
        };
        self.write(
            MEASUREMENT,
            log_time_ns,
            m.header.stamps.vision_out_ns,
            &data,
        )
    }

    /// A command (in the ROS 2 form, on `/cmd_vel` too).
    pub fn command(&mut self, c: &VelocityCommand, log_time_ns: u64) -> Result<()> {
        let issued_ns = c.header.stamps.control_out_ns;
        match self.format {
            RecordFormat::Foxglove => {
                self.write(COMMAND, log_time_ns, issued_ns, &serde_json::to_vec(c)?)
            }
            RecordFormat::Ros2 => {
                let whole = cdr::encode(&vservo_msgs::Command::from(c))?;
                self.write(COMMAND, log_time_ns, issued_ns, &whole)?;
                let twist = cdr::encode(&robot_messages::cmd_vel(c))?;
                self.write(CMD_VEL, log_time_ns, issued_ns, &twist)
            }
        }
    }

    /// A drive state (in the ROS 2 form, as `/odom` and `/tf` too, and `/path` when
    /// it is due).
    pub fn state(&mut self, s: &DriveState, log_time_ns: u64) -> Result<()> {
        match self.format {
            RecordFormat::Foxglove => {
                self.write(STATE, log_time_ns, log_time_ns, &serde_json::to_vec(s)?)
            }
            RecordFormat::Ros2 => {
                let at = s.published_ns;
                let whole = cdr::encode(&vservo_msgs::State::from(s))?;
                self.write(STATE, log_time_ns, at, &whole)?;
                let odom = cdr::encode(&robot_messages::odometry(s))?;
                self.write(ODOM, log_time_ns, at, &odom)?;
                let tf = cdr::encode(&robot_messages::transform(s))?;
                self.write(TF, log_time_ns, at, &tf)?;
                match self.path.add(s, log_time_ns) {
                    Some(path) => self.write(PATH, log_time_ns, at, &cdr::encode(&path)?),
                    None => Ok(()),
                }
            }
        }
    }

    /// Writes the last `/path` (ROS 2 form), the summary, and closes the file.
    pub fn finish(mut self) -> Result<()> {
        if self.format == RecordFormat::Ros2 {
            if let Some(path) = self.path.finish() {
                let at = self.last_log_ns;
                self.write(PATH, at, at, &cdr::encode(&path)?)?;
            }
        }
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
