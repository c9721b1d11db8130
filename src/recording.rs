//! A recorded run (`vservo run --record FILE.mcap`, either form of
//! `--record-format`) read back with the `mcap` crate: what `vservo report` plots and
//! `vservo replay` runs again.

use crate::ros2_recording::{self as ros2, cdr, vservo_msgs};
use crate::run::recorder::TOPICS;
use anyhow::{anyhow, bail, Context, Result};
use base64::Engine;
use serde::de::DeserializeOwned;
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

/// How a channel's messages are encoded.
#[derive(Clone, Copy)]
enum Form {
    /// JSON (`--record-format foxglove`).
    Json,
    /// CDR (`--record-format ros2`).
    Ros2,
}

/// The channels the reader takes, in either form.
enum Channel {
    Frame(Form),
    Measurement(Form),
    Command(Form),
    State(Form),
}

/// What `topic` holds; `None` for a channel the reader does not need (the ROS 2
/// form's `/cmd_vel`, `/odom`, `/tf`, `/path`, or another tool's).
fn channel_kind(topic: &str) -> Option<Channel> {
    let kinds = [
        Channel::Frame,
        Channel::Measurement,
        Channel::Command,
        Channel::State,
    ];
    let json = TOPICS.iter().position(|t| *t == topic);
    let cdr = ros2::CHANNELS[..4].iter().position(|c| c.topic == topic);
    match (json, cdr) {
        (Some(i), _) => Some(kinds[i](Form::Json)),
        (None, Some(i)) => Some(kinds[i](Form::Ros2)),
        (None, None) => None,
    }
}

/// A message of the pipeline's type `T`: as JSON, or as its ROS 2 form `R`.
fn decode<T: DeserializeOwned, R: DeserializeOwned + Into<T>>(
    form: Form,
    data: &[u8],
) -> Result<T> {
    Ok(match form {
        Form::Json => serde_json::from_slice(data)?,
        Form::Ros2 => cdr::decode::<R>(data)?.into(),
    })
}

/// A `foxglove.CompressedImage` JSON frame.
fn json_frame(data: &[u8]) -> Result<RecordedFrame> {
    let img: CompressedImage = serde_json::from_slice(data)?;
    let data = base64::engine::general_purpose::STANDARD.decode(img.data.as_bytes())?;
    let capture_ns = img
        .timestamp
        .sec
        .checked_mul(1_000_000_000)
        .and_then(|ns| ns.checked_add(img.timestamp.nsec))
        .context("a stamp past 2^64 ns")?;
    Ok(RecordedFrame { capture_ns, data })
}

/// A `sensor_msgs/CompressedImage` CDR frame.
fn ros2_frame(data: &[u8]) -> Result<RecordedFrame> {
    let img: vs_ros2::messages::CompressedImage = cdr::decode(data)?;
    if img.header.stamp.sec < 0 || img.header.stamp.nanosec >= 1_000_000_000 {
        bail!("a stamp out of range: {:?}", img.header.stamp);
    }
    Ok(RecordedFrame {
        capture_ns: img.header.stamp.as_ns(),
        data: img.data,
    })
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
        let Some(kind) = channel_kind(topic) else {
            return Ok(());
        };
        match kind {
            Channel::State(form) => rec.states.push((
                t,
                decode::<_, vservo_msgs::State>(form, data).with_context(parse_err)?,
            )),
            Channel::Command(form) => rec.commands.push((
                t,
                decode::<_, vservo_msgs::Command>(form, data).with_context(parse_err)?,
            )),
            Channel::Measurement(form) => rec.measurements.push((
                t,
                decode::<_, vservo_msgs::Measurement>(form, data).with_context(parse_err)?,
            )),
            Channel::Frame(form) => {
                rec.frame_count += 1;
                if with_frames {
                    let frame = match form {
                        Form::Json => json_frame(data),
                        Form::Ros2 => ros2_frame(data),
                    };
                    rec.frames.push(frame.with_context(parse_err)?);
                }
            }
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
            "{} holds none of the pipeline's channels ({}; or in the ROS 2 form {})",
            path.display(),
            TOPICS.join(", "),
            ros2::CHANNELS.map(|c| c.topic)[..4].join(", ")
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
    use crate::run::recorder::{ImageEncoding, RawFrame, RecordFormat, Recorder};
    use rand::{Rng, SeedableRng};
    use vs_ipc_types::wire::{WireBool, WireEnum};
    use vs_ipc_types::{PixelFormat, PoseMsg, MAX_FEATURES};

    /// The `i`-th of a run's messages, every field set from `rng`, and one boolean
    /// byte and one enum code that are not valid values.
    fn messages(
        rng: &mut impl Rng,
        i: u64,
    ) -> (RawFrame, EpipoleMeasurement, VelocityCommand, DriveState) {
        let t = 1_000_000_000 + i * 33_000_000;
        let frame = RawFrame {
            capture_ns: t,
            width_px: 32,
            height_px: 24,
            format: if i.is_multiple_of(2) {
                PixelFormat::Gray8
            } else {
                PixelFormat::Rgb8
            },
            pixels: (0..32 * 24 * if i.is_multiple_of(2) { 1 } else { 3 })
                .map(|_| rng.random())
                .collect(),
        };
        let mut header = vs_ipc_types::MessageHeader {
            sequence: i,
            ..Default::default()
        };
        header.stamps.capture_ns = t;
        header.stamps.vision_out_ns = t + rng.random_range(1..9_000_000);
        header.stamps.control_out_ns = t + rng.random_range(9_000_000..20_000_000);
        let mut m = EpipoleMeasurement {
            header,
            status: WireEnum::from_raw(rng.random_range(0..9)),
            method: WireEnum::from_raw(rng.random_range(0..5)),
            epipoles_defined: WireBool::from_raw(rng.random_range(0..3)),
            e_au_m: rng.random(),
            e_du_m: -rng.random::<f64>(),
            rotation_defined: true.into(),
            heading_error_rad: rng.random(),
            feature_count: rng.random_range(0..MAX_FEATURES as u32),
            inliers: rng.random(),
            residual_px: rng.random(),
            d_m2: rng.random(),
            ..EpipoleMeasurement::default()
        };
        m.rotation[1][2] = rng.random();
        m.features_px[MAX_FEATURES - 1] = [rng.random(), rng.random()];
        let c = VelocityCommand {
            header,
            v_m_s: rng.random(),
            omega_rad_s: -rng.random::<f64>(),
            step: rng.random_range(0..5),
            holding: WireBool::from_raw(rng.random_range(0..3)),
            hold_source: WireEnum::from_raw(rng.random_range(0..5)),
            session_token: 0,
        };
        let pose = |rng: &mut dyn rand::RngCore| PoseMsg {
            x_m: rng.random(),
            y_m: rng.random(),
            theta_rad: rng.random(),
        };
        let s = DriveState {
            header,
            frame_stamps: header.stamps,
            true_pose: pose(rng),
            odometry: pose(rng),
            applied_v_m_s: rng.random(),
            commanded_omega_rad_s: rng.random(),
            fault: WireEnum::from_raw(rng.random_range(0..9)),
            published_ns: t + 3,
            stale_commands_refused: rng.random(),
            malformed_commands_refused: rng.random(),
            ..DriveState::default()
        };
        (frame, m, c, s)
    }

    /// A small but complete recording in `format`: frames, measurements, commands and
    /// states; with them, what was recorded.
    fn recording(dir: &Path, format: RecordFormat) -> (Vec<u8>, Recording) {
        let path = dir.join("good.mcap");
        let mut rec = Recorder::create(&path, ImageEncoding::Png, format).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut sent = Recording::default();
        for i in 0..40u64 {
            let (frame, m, c, s) = messages(&mut rng, i);
            let t = frame.capture_ns;
            rec.frame(&frame, t).unwrap();
            rec.measurement(&m, t + 1).unwrap();
            rec.command(&c, t + 2).unwrap();
            rec.state(&s, t + 3).unwrap();
            sent.measurements.push((0.0, m));
            sent.commands.push((0.0, c));
            sent.states.push((0.0, s));
        }
        rec.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        (bytes, sent)
    }

    /// The ROS 2 form carries every field of every message, bit for bit, an invalid
    /// boolean byte or enum code included; the frames are the same bytes in both forms.
    #[test]
    fn both_forms_read_back_every_message_as_it_was_recorded() {
        let mut frames = vec![];
        for format in [RecordFormat::Foxglove, RecordFormat::Ros2] {
            let dir = tempfile::tempdir().unwrap();
            let (_, sent) = recording(dir.path(), format);
            let back = read(&dir.path().join("good.mcap"), true).unwrap();
            assert_eq!(back.frame_count, 40, "{format:?}");
            let values = |r: &Recording| {
                (
                    r.measurements.iter().map(|m| m.1).collect::<Vec<_>>(),
                    r.commands.iter().map(|m| m.1).collect::<Vec<_>>(),
                    r.states.iter().map(|m| m.1).collect::<Vec<_>>(),
                )
            };
            assert!(values(&back) == values(&sent), "{format:?}");
            frames.push(
                back.frames
                    .iter()
                    .map(|f| (f.capture_ns, f.data.clone()))
                    .collect::<Vec<_>>(),
            );
        }
        assert_eq!(frames[0].len(), 40);
        assert!(frames[0] == frames[1], "the same frames in both forms");
    }

    /// The session token is what lets a process command the drive: the ROS 2 form
    /// leaves it out.
    #[test]
    fn the_ros2_form_records_no_session_token() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("token.mcap");
        let mut rec = Recorder::create(&path, ImageEncoding::Png, RecordFormat::Ros2).unwrap();
        let token = 0x5eed_cafe_f00d_beef_u64;
        let c = VelocityCommand {
            session_token: token,
            ..VelocityCommand::default()
        };
        rec.command(&c, 1).unwrap();
        rec.state(&DriveState::default(), 2).unwrap();
        rec.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert!(!bytes.windows(8).any(|w| w == token.to_le_bytes()));
        assert_eq!(read(&path, false).unwrap().commands[0].1.session_token, 0);
    }

    /// What `vservo report` and `vservo replay` do first: read the file. Every
    /// truncation and every corruption either reads (a flipped byte in a field that
    /// nothing checks) or gives an error naming the file; none panics. Both forms.
    #[test]
    fn a_truncated_or_corrupted_recording_is_an_error_naming_the_file_never_a_panic() {
        for format in [RecordFormat::Foxglove, RecordFormat::Ros2] {
            let dir = tempfile::tempdir().unwrap();
            let (good, _) = recording(dir.path(), format);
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
                "{format:?}: most variants are refused ({errors} errors)"
            );
        }
    }
}
