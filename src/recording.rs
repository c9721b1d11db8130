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

/// Reads `path`; with `with_frames`, decodes the frames' base64 too. Fails on a file
/// that is not MCAP, a corrupt record, or a recording without the pipeline's channels.
pub fn read(path: &Path, with_frames: bool) -> Result<Recording> {
    let bytes = std::fs::read(path).with_context(|| format!("read {}", path.display()))?;
    let mut rec = Recording::default();
    let mut t0 = None;
    for message in mcap::MessageStream::new(&bytes)
        .with_context(|| format!("{} is not an MCAP file", path.display()))?
    {
        let m = message.with_context(|| format!("corrupt record in {}", path.display()))?;
        let t = (m.log_time - *t0.get_or_insert(m.log_time)) as f64 * 1e-9;
        let topic = m.channel.topic.as_str();
        let parse_err = || format!("{}: a {topic} message does not parse", path.display());
        match topic {
            "/drive/state" => rec
                .states
                .push((t, serde_json::from_slice(&m.data).with_context(parse_err)?)),
            "/control/velocity" => rec
                .commands
                .push((t, serde_json::from_slice(&m.data).with_context(parse_err)?)),
            "/vision/epipoles" => rec
                .measurements
                .push((t, serde_json::from_slice(&m.data).with_context(parse_err)?)),
            "/camera/image" => {
                rec.frame_count += 1;
                if with_frames {
                    let img: CompressedImage =
                        serde_json::from_slice(&m.data).with_context(parse_err)?;
                    let data = base64::engine::general_purpose::STANDARD
                        .decode(img.data.as_bytes())
                        .with_context(parse_err)?;
                    rec.frames.push(RecordedFrame {
                        capture_ns: img.timestamp.sec * 1_000_000_000 + img.timestamp.nsec,
                        data,
                    });
                }
            }
            _ => {}
        }
    }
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
