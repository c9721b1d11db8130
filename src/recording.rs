//! A recorded run (`vservo run --record FILE.mcap`) read back with the `mcap` crate:
//! what `vservo report` plots and `vservo replay` runs again.

use crate::run::recorder::TOPICS;
use anyhow::{anyhow, bail, Context, Result};
use base64::Engine;
use serde::Deserialize;
use std::path::Path;
use vs_ipc_types::{DriveState, EpipoleMeasurement, VelocityCommand};

/// One recorded camera frame: its capture stamp and its encoded image.
pub struct RecordedFrame {
    /// `header.stamps.capture_ns` of the frame, which its measurement carries too.
    pub capture_ns: u64,
    /// The encoded image.
    pub data: Vec<u8>,
}

/// What a recording holds, each channel in recording order, `t` in seconds from its
/// first message.
#[derive(Default)]
pub struct Recording {
    /// `/drive/state`.
    pub states: Vec<(f64, DriveState)>,
    /// `/control/velocity`.
    pub commands: Vec<(f64, VelocityCommand)>,
    /// `/vision/epipoles`.
    pub measurements: Vec<(f64, EpipoleMeasurement)>,
    /// `/camera/image`, only if asked for (they are most of the file).
    pub frames: Vec<RecordedFrame>,
    /// Frames in the file, read or not.
    pub frame_count: usize,
}

#[derive(Deserialize)]
struct CompressedImage {
    timestamp: Stamp,
    data: String,
}

#[derive(Deserialize)]
struct Stamp {
    sec: u64,
    nsec: u64,
}

/// Longest record, or decompressed chunk, that a recording may hold, bytes. A
/// corrupted length field must give an error, not an allocation of exabytes: `mcap`'s
/// `MessageStream` sets no limit, and aborted the process on such a file.
const RECORD_LENGTH_LIMIT: usize = 256 << 20;

/// Calls `on(topic, log_time_ns, data)` for every message of an MCAP file, in file
/// order.
///
/// Chunks are decompressed and checked here, not by `mcap`'s reader: on a corrupted
/// zstd chunk, `mcap` 0.24 spun forever (found by the corruption test below; kept for
/// 0.26, which the test still runs against this reader, not mcap's). Here a
/// chunk is decompressed into at most its declared size, and refused if its CRC or
/// its records' lengths do not add up.
fn for_each_message(
    bytes: &[u8],
    mut on: impl FnMut(&str, u64, &[u8]) -> Result<()>,
) -> Result<()> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT),
    );
    let mut topics = std::collections::HashMap::<u16, String>::new();
    let mut rest = bytes;
    while let Some(event) = reader.next_event() {
        match event.context("corrupt record")? {
            LinearReadEvent::ReadRequest(need) => {
                if rest.is_empty() {
                    bail!("the file ends inside a record (truncated)");
                }
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                handle_record(opcode, data, &mut topics, &mut on, false)?;
            }
        }
    }
    Ok(())
}

/// One record of the file, or of a chunk.
fn handle_record(
    opcode: u8,
    data: &[u8],
    topics: &mut std::collections::HashMap<u16, String>,
    on: &mut impl FnMut(&str, u64, &[u8]) -> Result<()>,
    in_chunk: bool,
) -> Result<()> {
    use mcap::records::Record;
    match mcap::parse_record(opcode, data).context("corrupt record")? {
        Record::Channel(c) => {
            topics.insert(c.id, c.topic);
        }
        Record::Message { header, data } => {
            let topic = topics.get(&header.channel_id).with_context(|| {
                format!(
                    "a message on channel {}, which no record declares",
                    header.channel_id
                )
            })?;
            on(topic, header.log_time, &data)?;
        }
        Record::Chunk { .. } if in_chunk => bail!("a chunk inside a chunk"),
        Record::Chunk { header, data } => {
            let size = usize::try_from(header.uncompressed_size)
                .ok()
                .filter(|s| *s <= RECORD_LENGTH_LIMIT)
                .with_context(|| format!("a chunk declares {} bytes", header.uncompressed_size))?;
            let content = match header.compression.as_str() {
                "" => data.to_vec(),
                "zstd" => zstd::bulk::decompress(&data, size).context("corrupt chunk")?,
                other => bail!("a chunk compressed with {other:?}, which recordings do not use"),
            };
            if content.len() != size {
                bail!(
                    "a chunk holds {} bytes, not the {size} it declares",
                    content.len()
                );
            }
            if header.uncompressed_crc != 0 && crc32fast::hash(&content) != header.uncompressed_crc
            {
                bail!("a chunk fails its CRC");
            }
            let mut inner = content.as_slice();
            while !inner.is_empty() {
                let (&op, after) = inner.split_first().context("corrupt chunk")?;
                let len = after
                    .get(..8)
                    .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
                    .context("a chunk's record is cut short")?;
                let body = usize::try_from(len)
                    .ok()
                    .and_then(|len| after.get(8..8usize.checked_add(len)?))
                    .context("a chunk's record is longer than the chunk")?;
                handle_record(op, body, topics, on, true)?;
                inner = &after[8 + body.len()..];
            }
        }
        _ => {}
    }
    Ok(())
}

/// Reads `path`; with `with_frames`, decodes the frames' base64 too. Fails on a file
/// that is not MCAP, a corrupt record, or a recording without the pipeline's channels.
pub fn read(path: &Path, with_frames: bool) -> Result<Recording> {
    let bytes = std::fs::read(path).with_context(|| format!("read {}", path.display()))?;
    let mut rec = Recording::default();
    let mut t0 = None;
    for_each_message(&bytes, |topic, log_time, data| {
        // Signed: a corrupted stamp before the first must not wrap.
        let t = (i128::from(log_time) - i128::from(*t0.get_or_insert(log_time))) as f64 * 1e-9;
        let parse_err = || format!("{}: a {topic} message does not parse", path.display());
        match topic {
            "/drive/state" => rec
                .states
                .push((t, serde_json::from_slice(data).with_context(parse_err)?)),
            "/control/velocity" => rec
                .commands
                .push((t, serde_json::from_slice(data).with_context(parse_err)?)),
            "/vision/epipoles" => rec
                .measurements
                .push((t, serde_json::from_slice(data).with_context(parse_err)?)),
            "/camera/image" => {
                rec.frame_count += 1;
                if with_frames {
                    let img: CompressedImage =
                        serde_json::from_slice(data).with_context(parse_err)?;
                    let data = base64::engine::general_purpose::STANDARD
                        .decode(img.data.as_bytes())
                        .with_context(parse_err)?;
                    rec.frames.push(RecordedFrame {
                        capture_ns: img
                            .timestamp
                            .sec
                            .checked_mul(1_000_000_000)
                            .and_then(|ns| ns.checked_add(img.timestamp.nsec))
                            .with_context(parse_err)?,
                        data,
                    });
                }
            }
            _ => {}
        }
        Ok(())
    })
    .with_context(|| {
        format!(
            "{} is not a readable MCAP recording (truncated or corrupted?)",
            path.display()
        )
    })?;
    if rec.states.is_empty() && rec.commands.is_empty() && rec.measurements.is_empty() {
        bail!(
            "{} holds none of the pipeline's channels ({})",
            path.display(),
            TOPICS.join(", ")
        );
    }
    if rec.states.is_empty() {
        return Err(anyhow!("{} holds no drive states", path.display()));
    }
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::recorder::{ImageEncoding, RawFrame, Recorder};
    use rand::{Rng, SeedableRng};
    use vs_ipc_types::PixelFormat;

    /// A small but complete recording: frames, measurements, commands and states.
    fn recording(dir: &Path) -> Vec<u8> {
        let path = dir.join("good.mcap");
        let mut rec = Recorder::create(&path, ImageEncoding::Png).unwrap();
        for i in 0..40u64 {
            let t = 1_000_000_000 + i * 33_000_000;
            let frame = RawFrame {
                capture_ns: t,
                width_px: 32,
                height_px: 24,
                format: PixelFormat::Gray8,
                pixels: (0..32 * 24)
                    .map(|p| ((p + i as usize) % 251) as u8)
                    .collect(),
            };
            rec.frame(&frame, t).unwrap();
            rec.measurement(&EpipoleMeasurement::default(), t + 1)
                .unwrap();
            rec.command(&VelocityCommand::default(), t + 2).unwrap();
            rec.state(&DriveState::default(), t + 3).unwrap();
        }
        rec.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let back = read(&path, true).unwrap();
        assert_eq!((back.frames.len(), back.states.len()), (40, 40));
        bytes
    }

    /// What `vservo report` and `vservo replay` do first: read the file. Every
    /// truncation and every corruption either reads (a flipped byte in a field that
    /// nothing checks) or gives an error naming the file; none panics.
    #[test]
    fn a_truncated_or_corrupted_recording_is_an_error_naming_the_file_never_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let good = recording(dir.path());
        let path = dir.path().join("bad.mcap");
        let mut variants: Vec<(String, Vec<u8>)> = vec![];
        let step = (good.len() / 300).max(1);
        for cut in (0..good.len()).step_by(step) {
            variants.push((format!("truncated to {cut} bytes"), good[..cut].to_vec()));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in 0..600 {
            let mut bytes = good.clone();
            for _ in 0..1 + n % 4 {
                let at = rng.random_range(0..bytes.len());
                bytes[at] ^= 1 << rng.random_range(0..8);
            }
            variants.push((format!("corruption {n}"), bytes));
        }
        let mut errors = 0;
        for (what, bytes) in &variants {
            std::fs::write(&path, bytes).unwrap();
            for with_frames in [false, true] {
                let result = std::panic::catch_unwind(|| read(&path, with_frames).map(|_| ()));
                match result {
                    Err(_) => panic!("{what}: reading panicked"),
                    Ok(Err(e)) => {
                        errors += 1;
                        let message = format!("{e:#}");
                        assert!(message.contains("bad.mcap"), "{what}: {message}");
                    }
                    Ok(Ok(())) => {}
                }
            }
        }
        assert!(
            errors > variants.len(),
            "most variants are refused ({errors} errors)"
        );
    }
}
