//! `vservo run --record FILE.mcap`: every stage's messages in one MCAP file that
//! Foxglove opens. The camera frames go in as `foxglove.CompressedImage`, JPEG at
//! quality [`super::foxglove_messages::JPEG_QUALITY`] or PNG ([`ImageEncoding`]); the other messages as JSON
//! with a JSON schema each.
//!
//! Why JPEG by default: with the camera's pixel noise PNG hardly compresses (docs/RESULTS.md,
//! "Recording": about ten times the size). JPEG is lossy, so vision on the replayed
//! frames departs slightly from the live run; PNG is lossless, and `vservo replay`
//! then reproduces every measurement and command bit for bit.

use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use vs_ipc_types::{DriveState, EpipoleMeasurement, VelocityCommand};

use super::foxglove_messages::message_schemas;
pub use super::foxglove_messages::{ImageEncoding, RawFrame, TOPICS};

type McapWriter = mcap::Writer<BufWriter<File>>;

/// Discards a writer whose output failed, without running its `Drop`: `mcap`'s `Drop`
/// finishes the file, and after a failed write (a full disk) 0.24's panicked ("self.writer
/// should never be None"); 0.26's tries the finish again on the failed file. The file
/// stays as written so far; the error that caused this is what the caller reports.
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
        let mut channels = [0u16; 4];
        for (slot, t) in channels.iter_mut().zip(message_schemas()?) {
            let id = writer.add_schema(t.schema_name, "jsonschema", &t.schema)?;
            *slot = writer.add_channel(id, t.topic, "json", &BTreeMap::new())?;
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

    /// How frames are encoded.
    pub fn encoding(&self) -> ImageEncoding {
        self.encoding
    }

    /// A camera frame, encoded here (the recorder thread encodes on its pool).
    #[cfg(test)]
    pub fn frame(&mut self, frame: &RawFrame, log_time_ns: u64) -> Result<()> {
        let data = super::foxglove_messages::compressed_image_json(
            frame,
            self.encoding,
            frame.capture_ns,
        )?;
        self.encoded_frame(&data, frame.capture_ns, log_time_ns)
    }

    /// A camera frame already encoded by
    /// [`compressed_image_json`](super::foxglove_messages::compressed_image_json) with
    /// [`Self::encoding`].
    pub fn encoded_frame(&mut self, data: &[u8], capture_ns: u64, log_time_ns: u64) -> Result<()> {
        self.write(0, log_time_ns, capture_ns, data)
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
