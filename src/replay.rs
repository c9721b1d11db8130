//! `vservo replay FILE.mcap --config CFG`: runs a recorded camera stream through the
//! vision and control code again and compares every measurement and command with the
//! recorded ones, for regression testing.
//!
//! The replay is in this process, not through the four processes: what the processes
//! add (which frame vision took, which measurement control had at each tick) is
//! nondeterministic timing, and the recording holds its outcome. The replay follows it:
//! - vision processes exactly the frames the live vision measured, in its order (the
//!   measurement carries the frame's capture stamp), through the same
//!   [`FrameMeasurer`] as the vision process;
//! - control computes once per recorded command, with the `dt` the process used
//!   ([`command_dt_s`](vs_control::ControlProcessConfig::command_dt_s) of the
//!   recorded `control_out_ns` stamps: control computes on its ticks and on every
//!   measurement), after consuming
//!   the measurements the live control had consumed (each command carries the stamps
//!   of the last one). The recorder must not miss commands
//!   ([`SMALL_CHANNEL_BUFFER`](vs_ipc_types::services::SMALL_CHANNEL_BUFFER), a
//!   recorder thread); a gap in their sequence numbers is an error.
//!
//! Three comparisons:
//! - **control on the recorded measurements**: deterministic, so every command must
//!   come out bit for bit;
//! - **vision on the recorded frames**, then **control on those measurements**:
//!   - frames recorded as PNG (`--record-images png`) are the pixels vision saw, so
//!     every measurement and command must come out bit for bit;
//!   - frames recorded as JPEG (the default) are not: see [`JPEG_TOLERANCE`].

use crate::run::deployment_file::DeploymentFile;
use anyhow::{bail, Context, Result};
use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use vs_imaging::calibration::CameraCalibration;
use vs_ipc_types::{
    EpipoleMeasurement, HoldSource, ImageFrame, MeasurementStatus, VelocityCommand,
};
use vs_laws::{Controller, HoldReason};
use vs_vision::frame_message::FrameMeasurer;

/// What `vservo replay` was asked to do.
pub struct ReplayOptions {
    /// The recording.
    pub mcap: PathBuf,
    /// The deployment file of the recorded run.
    pub config: PathBuf,
    /// Folder for the rendered desired image.
    pub out: PathBuf,
}

/// How far vision on JPEG-recorded frames may depart from the live run.
///
/// JPEG at quality 95 changes pixels by about a gray level, as the camera's own noise
/// does from one frame to the next, so the measurements move by a fraction of their
/// frame-to-frame jitter. Measured (docs/RESULTS.md, "Replay", and the pipeline test's output):
/// the median epipole bearing moved by 0.075-0.10 of its jitter and the median heading
/// by 0.16-0.22 of its jitter in the other runs measured, but by 0.25 and 0.81 in one CI run. That
/// run's cause is not established: the message does not record which fit gave the
/// heading (the pure-rotation flag), so a flag flipping near the goal cannot be told
/// from JPEG noise. The tolerances, 0.5 and 1.0 jitters, bound the medians by half
/// and one frame-to-frame change: a wrong `K` or colour order moves them by many.
/// Maxima are reported, not bounded: over some 1,400 frames a few sit
/// where the homography trades rotation for translation, and one such frame moved the
/// heading by 0.04 rad (the maximum is 0.002-0.003 rad in other runs).
///
/// There is no per-command tolerance for JPEG frames, deliberately: the laws have
/// switches (the dead-zone compensation's sign, the step thresholds, the finite-time
/// law's sign terms), a measurement a hundredth of a pixel off can flip one, and the
/// replay is open loop (the recorded images do not follow the replayed commands), so
/// the command streams drift apart after a flip. What is bounded instead is when each
/// step begins.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Tolerance {
    /// Median bearing difference of the epipoles (`atan(e / f)`), in units of the
    /// recorded run's median frame-to-frame bearing change.
    pub median_bearing_jitters: f64,
    /// Median heading difference, in units of the recorded run's median
    /// frame-to-frame heading change.
    pub median_heading_jitters: f64,
    /// Measurements whose validity may differ (a frame at the edge of detection).
    pub status_mismatches: usize,
    /// Fraction of the measurements valid in both runs whose method differs (a frame
    /// at the edge of the degeneracy test between `F` and the homography).
    pub method_mismatch_fraction: f64,
    /// How much later or earlier steps 2 and 3 may begin, camera frames. Step 2
    /// follows step 1's plain rotation law (measured: 2.4-2.6 frames); step 3 begins
    /// when step 2's noisy thresholds are crossed, with the controller's state already
    /// apart (measured: 3.2, 4.8 and, in one CI run, 43 frames, 1.45 s).
    pub transition_frames: [f64; 2],
}

/// The tolerances for JPEG-recorded frames.
pub const JPEG_TOLERANCE: Tolerance = Tolerance {
    median_bearing_jitters: 0.5,
    median_heading_jitters: 1.0,
    status_mismatches: 2,
    method_mismatch_fraction: 0.05,
    transition_frames: [10.0, 90.0],
};

/// How one replayed command stream compares with the recorded one.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CommandAgreement {
    /// Commands compared.
    pub compared: usize,
    /// Bit-for-bit equal `(v, omega, step, holding)`.
    pub exact: usize,
    /// Ticks in different steps.
    pub step_mismatch_ticks: usize,
    /// Largest `|dv|` over ticks in the same step, m/s.
    pub max_abs_dv_m_s: f64,
    /// Largest `|d omega|` over ticks in the same step, rad/s.
    pub max_abs_domega_rad_s: f64,
    /// Tick (counted from the recording's first command) at which steps 2, 3 and the
    /// end (4) begin, recorded and replayed.
    pub transitions: [[Option<u64>; 2]; 3],
}

impl CommandAgreement {
    /// Every command came out bit for bit.
    pub fn exact(&self) -> bool {
        self.exact == self.compared
    }
}

/// How the replayed measurements compare with the recorded ones.
#[derive(Debug, Clone, Default, Serialize)]
pub struct MeasurementAgreement {
    /// Measurements replayed from a recorded frame.
    pub replayed: usize,
    /// Measurements whose frame is not in the recording (kept as recorded).
    pub frames_missing: usize,
    /// Replayed measurements equal to the recorded ones bit for bit.
    pub exact: usize,
    /// Measurements valid in one run and not in the other.
    pub status_mismatches: usize,
    /// Measurements valid in both runs.
    pub valid_in_both: usize,
    /// Of those, measured by different methods (`fundamental`, `homography`,
    /// `pure_rotation`): their epipoles and headings are not compared, since like is
    /// compared with like only.
    pub method_mismatches: usize,
    /// Largest bearing difference of an epipole (`atan(e / f)`), rad.
    pub max_epipole_bearing_rad: f64,
    /// Median bearing difference, rad.
    pub median_epipole_bearing_rad: f64,
    /// Largest heading difference, rad.
    pub max_abs_heading_rad: f64,
    /// Median heading difference, rad.
    pub median_abs_heading_rad: f64,
}

/// The replay's verdict, as `vservo replay` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct ReplaySummary {
    /// Frames, measurements and commands in the recording.
    pub recorded: [usize; 3],
    /// Every frame is PNG: the replay must then be exact end to end.
    pub frames_lossless: bool,
    /// Median frame-to-frame change of the recorded epipoles' bearings, rad.
    pub bearing_jitter_rad: f64,
    /// Median frame-to-frame change of the recorded heading, rad.
    pub heading_jitter_rad: f64,
    /// Control on the recorded measurements.
    pub control_on_recorded_measurements: CommandAgreement,
    /// Vision on the recorded frames.
    pub vision_on_recorded_frames: MeasurementAgreement,
    /// Control on the replayed measurements.
    pub control_on_replayed_measurements: CommandAgreement,
    /// The tolerances applied to JPEG frames (`None` for PNG: exact).
    pub tolerance: Option<Tolerance>,
    /// Control on the recorded measurements reproduced every command exactly.
    pub control_exact: bool,
    /// PNG frames: every measurement and command came out exactly. JPEG frames: the
    /// measurements and transitions stayed within `tolerance`.
    pub frames_agree: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The bearings `atan(e / f)` of both epipoles, if defined: bounded where the
/// epipoles themselves run off to infinity (a baseline parallel to the image plane).
fn bearings(m: &EpipoleMeasurement, focal_length_m: f64) -> Option<[f64; 2]> {
    (m.status == MeasurementStatus::Valid && m.epipoles_defined.is_true()).then(|| {
        [
            m.e_au_m.atan2(focal_length_m),
            m.e_du_m.atan2(focal_length_m),
        ]
    })
}

fn bearing_difference(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).abs().max((a[1] - b[1]).abs())
}

/// Runs the controller over `measurements` as the live control consumed `recorded`
/// (same positions), one tick per recorded command; compares with the commands.
fn replay_control(
    file: &DeploymentFile,
    recorded: &[EpipoleMeasurement],
    measurements: &[EpipoleMeasurement],
    commands: &[VelocityCommand],
) -> Result<CommandAgreement> {
    let mut controller = Controller::new(file.control.law).context("control config")?;
    let mut previous_ns: Option<u64> = None;
    let position: HashMap<u64, usize> = recorded
        .iter()
        .enumerate()
        .map(|(i, m)| (m.header.stamps.vision_out_ns, i))
        .collect();
    // The last command is control's stop on SIGTERM, not a tick.
    let last_is_stop = commands
        .last()
        .is_some_and(|c| c.holding.is_true() && c.v_m_s == 0.0 && c.omega_rad_s == 0.0);
    let ticks = &commands[..commands.len() - usize::from(last_is_stop)];
    let mut agreement = CommandAgreement::default();
    let mut fed: Option<usize> = None;
    if ticks.first().is_some_and(|c| c.header.sequence != 0) {
        bail!(
            "the recording starts at command {}, after control did",
            ticks[0].header.sequence
        );
    }
    for (k, pair) in ticks.windows(2).enumerate() {
        // Sequence 0 again: control restarted (a new controller, a late subscriber).
        if pair[1].header.sequence != pair[0].header.sequence + 1 && pair[1].header.sequence != 0 {
            bail!("the recording misses commands {} to {} (after {k} ticks): control cannot be replayed tick by tick", pair[0].header.sequence + 1, pair[1].header.sequence.saturating_sub(1));
        }
    }
    for (i, cmd) in ticks.iter().enumerate() {
        if i > 0 && cmd.header.sequence == 0 {
            controller = Controller::new(file.control.law).context("control config")?;
            fed = None;
            previous_ns = None;
        }
        let dt = file
            .control
            .command_dt_s(previous_ns, cmd.header.stamps.control_out_ns);
        previous_ns = Some(cmd.header.stamps.control_out_ns);
        let consumed = match cmd.header.stamps.vision_out_ns {
            0 => None,
            ns => Some(*position.get(&ns).with_context(|| {
                format!(
                    "command {} follows a measurement the recording does not hold",
                    cmd.header.sequence
                )
            })?),
        };
        if let Some(last) = consumed {
            // A late subscriber gets the newest sample only (history 1): at the first
            // consumption, feed just that one.
            let from = fed.map_or(last, |f| f + 1);
            for m in measurements[from.min(last + 1)..=last]
                .iter()
                .filter(|m| !vs_control::is_flagged(m))
            {
                match vs_control::measurement_from_wire_in_view(m, &file.scene.camera) {
                    Some(x) => controller.on_measurement(x),
                    None => controller.on_invalid_measurement(),
                }
            }
            fed = Some(last.max(fed.unwrap_or(0)));
        }
        // The live control measured the measurement's age at the tick's clock reading,
        // which it stamped as the command's `control_out_ns`.
        let age_s = vs_laws::measurement_age_s(
            cmd.header.stamps.capture_ns,
            cmd.header.stamps.control_out_ns,
        );
        // A hold that the drive's state decided is not in the measurements: do what
        // the live control did.
        let out = match cmd.hold_source.get() {
            Some(HoldSource::DriveFault) => controller.hold_for(HoldReason::DriveFault),
            Some(HoldSource::DriveSilent) => controller.hold_for(HoldReason::DriveSilent),
            _ => controller.tick_with_measurement_age(dt, age_s),
        };
        let (v, w, step, hold) = (
            out.command.v_m_s,
            out.command.omega_rad_s,
            u32::from(out.phase.step()),
            out.hold.is_some(),
        );
        agreement.compared += 1;
        for (k, first_tick_of) in [2u32, 3, 4].into_iter().enumerate() {
            let slot = &mut agreement.transitions[k];
            if slot[0].is_none() && cmd.step == first_tick_of {
                slot[0] = Some(i as u64);
            }
            if slot[1].is_none() && step == first_tick_of {
                slot[1] = Some(i as u64);
            }
        }
        if (v.to_bits(), w.to_bits(), step, hold)
            == (
                cmd.v_m_s.to_bits(),
                cmd.omega_rad_s.to_bits(),
                cmd.step,
                cmd.holding.is_true(),
            )
        {
            agreement.exact += 1;
        }
        if step == cmd.step {
            agreement.max_abs_dv_m_s = agreement.max_abs_dv_m_s.max((v - cmd.v_m_s).abs());
            agreement.max_abs_domega_rad_s = agreement
                .max_abs_domega_rad_s
                .max((w - cmd.omega_rad_s).abs());
        } else {
            agreement.step_mismatch_ticks += 1;
        }
    }
    Ok(agreement)
}

/// Decodes a recorded frame into `frame` (reused from frame to frame: a wire frame is
/// 2.8 MB), with `cal`'s intrinsics.
fn decode_into(
    frame: &mut ImageFrame,
    data: &[u8],
    size: (u32, u32),
    cal: &CameraCalibration,
) -> Result<()> {
    let buf: Vector<u8> = Vector::from_slice(data);
    let image: Mat = opencv::imgcodecs::imdecode(&buf, opencv::imgcodecs::IMREAD_UNCHANGED)
        .context("decode a recorded frame")?;
    if image.empty() {
        bail!("a recorded frame does not decode");
    }
    [frame.fx_px, frame.fy_px, frame.cx_px, frame.cy_px] =
        [cal.k[(0, 0)], cal.k[(1, 1)], cal.k[(0, 2)], cal.k[(1, 2)]];
    vs_camera::frame_fill::fill_frame(frame, &image, size)
}

/// Replays `opts.mcap`; returns the comparison.
pub fn replay(opts: &ReplayOptions) -> Result<ReplaySummary> {
    let file: DeploymentFile = vs_deployment::load(&opts.config)?;
    let rec = crate::recording::read(&opts.mcap, true)?;
    let recorded: Vec<EpipoleMeasurement> = rec.measurements.iter().map(|(_, m)| *m).collect();
    let commands: Vec<VelocityCommand> = rec.commands.iter().map(|(_, c)| *c).collect();
    if recorded.is_empty() || commands.is_empty() {
        bail!(
            "{}: no measurements or no commands to replay",
            opts.mcap.display()
        );
    }
    let control_on_recorded_measurements = replay_control(&file, &recorded, &recorded, &commands)?;

    std::fs::create_dir_all(&opts.out).with_context(|| format!("create {}", opts.out.display()))?;
    let desired = match &file.vision.desired_image {
        Some(p) => p.clone(),
        None => {
            let p = opts.out.join("desired.png");
            crate::run::render_desired_file(&opts.config, &p)?;
            p
        }
    };
    let mut measurer = FrameMeasurer::new(&file.scene, &file.vision, &desired)?;
    let cal =
        CameraCalibration::for_scene(&file.scene.camera, file.scene.calibration_file.as_deref())?;
    let size = (file.scene.camera.width_px, file.scene.camera.height_px);
    let frames: HashMap<u64, &crate::recording::RecordedFrame> =
        rec.frames.iter().map(|f| (f.capture_ns, f)).collect();
    let mut vision = MeasurementAgreement::default();
    let mut replayed = Vec::with_capacity(recorded.len());
    let mut wire_frame = ImageFrame::new_boxed();
    let mut bearing_diffs = Vec::new();
    let mut heading_diffs = Vec::new();
    let f = file.scene.camera.focal_length_m;
    let progress_every = (recorded.len() / 10).max(1);
    for (i, m) in recorded.iter().enumerate() {
        if i % progress_every == 0 {
            eprintln!("replay: measurement {i} of {}", recorded.len());
        }
        let frame = (m.status != MeasurementStatus::NoFrame)
            .then(|| frames.get(&m.header.stamps.capture_ns))
            .flatten();
        let again = match frame {
            Some(f) => {
                vision.replayed += 1;
                decode_into(&mut wire_frame, &f.data, size, &cal)?;
                let again = measurer.measure(&wire_frame, m.header);
                // Only what was measured again counts: a copied "no frame" measurement
                // (the camera silent past vision's deadline) is equal by construction.
                if serde_json::to_vec(&again)? == serde_json::to_vec(m)? {
                    vision.exact += 1;
                }
                again
            }
            None => {
                vision.frames_missing += usize::from(m.status != MeasurementStatus::NoFrame);
                *m
            }
        };
        if (again.status == MeasurementStatus::Valid) != (m.status == MeasurementStatus::Valid) {
            vision.status_mismatches += 1;
        }
        let both_valid =
            again.status == MeasurementStatus::Valid && m.status == MeasurementStatus::Valid;
        vision.valid_in_both += usize::from(both_valid);
        if both_valid && again.method.get() != m.method.get() {
            vision.method_mismatches += 1;
            replayed.push(again);
            continue;
        }
        if let (Some(a), Some(b)) = (bearings(&again, f), bearings(m, f)) {
            let d = bearing_difference(a, b);
            vision.max_epipole_bearing_rad = vision.max_epipole_bearing_rad.max(d);
            bearing_diffs.push(d);
            let dh = (again.heading_error_rad - m.heading_error_rad).abs();
            vision.max_abs_heading_rad = vision.max_abs_heading_rad.max(dh);
            heading_diffs.push(dh);
        }
        replayed.push(again);
    }
    vision.median_epipole_bearing_rad = median(bearing_diffs);
    vision.median_abs_heading_rad = median(heading_diffs);
    let control_on_replayed_measurements = replay_control(&file, &recorded, &replayed, &commands)?;

    let defined: Vec<[f64; 2]> = recorded.iter().filter_map(|m| bearings(m, f)).collect();
    let bearing_jitter_rad = median(
        defined
            .windows(2)
            .map(|w| bearing_difference(w[1], w[0]))
            .collect(),
    );
    let headings: Vec<f64> = recorded
        .iter()
        .filter(|m| m.status == MeasurementStatus::Valid && m.rotation_defined.is_true())
        .map(|m| m.heading_error_rad)
        .collect();
    let heading_jitter_rad = median(headings.windows(2).map(|w| (w[1] - w[0]).abs()).collect());
    let frames_lossless =
        !rec.frames.is_empty() && rec.frames.iter().all(|f| f.data.starts_with(b"\x89PNG"));
    let c = &control_on_replayed_measurements;
    let (tolerance, frames_agree) = if frames_lossless {
        (
            None,
            vision.frames_missing == 0 && vision.exact == vision.replayed && c.exact(),
        )
    } else {
        let t = JPEG_TOLERANCE;
        let ticks_per_frame = file.control.rate_hz / file.camera.rate_hz;
        // Steps 2 and 3 only: the recording ends when the live run converged, so a
        // replay a few frames behind it has no frames left to converge on.
        let transitions_close =
            c.transitions[..2]
                .iter()
                .zip(t.transition_frames)
                .all(|(tr, frames)| match tr {
                    [Some(a), Some(b)] => (*a as f64 - *b as f64).abs() <= frames * ticks_per_frame,
                    [None, None] => true,
                    _ => false,
                });
        let agree = vision.median_epipole_bearing_rad
            <= t.median_bearing_jitters * bearing_jitter_rad
            && vision.median_abs_heading_rad <= t.median_heading_jitters * heading_jitter_rad
            && vision.status_mismatches <= t.status_mismatches
            && vision.method_mismatches as f64
                <= t.method_mismatch_fraction * vision.valid_in_both as f64
            && transitions_close;
        (Some(t), agree)
    };
    Ok(ReplaySummary {
        recorded: [rec.frame_count, recorded.len(), commands.len()],
        frames_lossless,
        bearing_jitter_rad,
        heading_jitter_rad,
        control_exact: control_on_recorded_measurements.exact(),
        control_on_recorded_measurements,
        vision_on_recorded_frames: vision,
        control_on_replayed_measurements,
        tolerance,
        frames_agree,
    })
}

/// `vservo replay`'s exit code: 0 if control on the recorded measurements was exact
/// and the frames agreed.
pub fn exit_code(s: &ReplaySummary) -> i32 {
    i32::from(!(s.control_exact && s.frames_agree))
}

/// Where the desired image goes by default.
pub fn default_out(mcap: &Path) -> PathBuf {
    mcap.with_extension("replay")
}
