//! `vservo report FILE.mcap --out DIR`: plots and a markdown summary of a recorded run
//! (also written by `vservo run --record` at the end of the run).

use crate::plots::{chart, Series, PALETTE};
use crate::recording::Recording;
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;
use vs_ipc_types::{EpipoleMeasurement, MeasurementMethod, MeasurementStatus, VelocityCommand};

/// Writes `DIR/*.png` and `DIR/report.md`; returns the markdown.
pub fn write(mcap_path: &Path, out: &Path) -> Result<String> {
    let rec = crate::recording::read(mcap_path, false)?;
    std::fs::create_dir_all(out).with_context(|| format!("create {}", out.display()))?;
    let valid: Vec<&(f64, EpipoleMeasurement)> = rec
        .measurements
        .iter()
        .filter(|(_, m)| m.status == MeasurementStatus::Valid)
        .collect();
    plot_trajectory(&rec, out)?;
    plot_epipoles(&valid, out)?;
    plot_methods(&rec, out)?;
    plot_commands(&rec, out)?;
    plot_feature_error(&valid, out)?;
    plot_feature_tracks(&valid, out)?;
    let latency = plot_latency(&rec, out)?;
    let md = markdown(mcap_path, &rec, valid.len(), &latency);
    std::fs::write(out.join("report.md"), &md)
        .with_context(|| format!("write {}", out.join("report.md").display()))?;
    Ok(md)
}

/// The measurements vision marked valid, with their times.
type Valid<'a> = [&'a (f64, EpipoleMeasurement)];

/// The model of a measurement: `None` unless valid.
fn method_of(m: &EpipoleMeasurement) -> MeasurementMethod {
    match (m.status.get(), m.method.get()) {
        (Some(MeasurementStatus::Valid), Some(method)) => method,
        _ => MeasurementMethod::None,
    }
}

/// `trajectory.png`: the drive's true pose on the floor, coloured by step.
fn plot_trajectory(rec: &Recording, out: &Path) -> Result<()> {
    // The step of each drive state: that of the latest command before it.
    let mut steps = Vec::with_capacity(rec.states.len());
    let mut k = 0;
    for (t, _) in &rec.states {
        while k + 1 < rec.commands.len() && rec.commands[k + 1].0 <= *t {
            k += 1;
        }
        steps.push(rec.commands.get(k).map_or(0, |c| c.1.step));
    }
    let trajectory: Vec<Series> = (1..=3)
        .map(|step| {
            let pts = rec
                .states
                .iter()
                .zip(&steps)
                .filter(|(_, s)| **s == step)
                .map(|((_, st), _)| (st.true_pose.x_m, st.true_pose.y_m))
                .collect();
            Series::dots(format!("step {step}"), pts, PALETTE[step as usize - 1])
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    chart(
        &out.join("trajectory.png"),
        "Trajectory on the floor (drive's pose)",
        "x (m)",
        "y (m)",
        &trajectory,
        true,
        false,
    )?;
    Ok(())
}

/// `epipoles.png`: both epipoles over time.
fn plot_epipoles(valid: &Valid<'_>, out: &Path) -> Result<()> {
    let epi = |f: fn(&EpipoleMeasurement) -> f64| {
        valid
            .iter()
            .filter(|(_, m)| m.epipoles_defined.is_true())
            .map(|(t, m)| (*t, f(m).clamp(-0.1, 0.1)))
            .collect::<Vec<_>>()
    };
    chart(
        &out.join("epipoles.png"),
        "Epipoles (clipped to +-0.1 m)",
        "t (s)",
        "m",
        &[
            Series::line("e_au", epi(|m| m.e_au_m), PALETTE[0]),
            Series::line("e_du", epi(|m| m.e_du_m), PALETTE[1]),
        ],
        false,
        false,
    )?;
    Ok(())
}

/// `method.png`: the model of every measurement over time.
fn plot_methods(rec: &Recording, out: &Path) -> Result<()> {
    // The model of every measurement over time, one row per method (0 none, 1
    // fundamental, 2 homography, 3 pure rotation: the wire order).
    let mut methods: Vec<Series> = MeasurementMethod::ALL
        .iter()
        .enumerate()
        .map(|(row, method)| {
            let pts = rec
                .measurements
                .iter()
                .filter(|(_, m)| method_of(m) == *method)
                .map(|(t, _)| (*t, row as f64))
                .collect();
            Series::dots(method.name(), pts, PALETTE[row % PALETTE.len()])
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    // Unlabelled white points fix the axis to every row, with room for the legend.
    methods.push(Series::dots(
        String::new(),
        vec![(0.0, -0.5), (0.0, 4.0)],
        plotters::style::WHITE,
    ));
    chart(
        &out.join("method.png"),
        "Measurement method (0 none, 1 fundamental, 2 homography, 3 pure rotation)",
        "t (s)",
        "method",
        &methods,
        false,
        false,
    )?;
    Ok(())
}

/// `velocity.png`: the commands over time.
fn plot_commands(rec: &Recording, out: &Path) -> Result<()> {
    let cmd = |f: fn(&VelocityCommand) -> f64| {
        rec.commands
            .iter()
            .map(|(t, c)| (*t, f(c)))
            .collect::<Vec<_>>()
    };
    chart(
        &out.join("velocity.png"),
        "Commands",
        "t (s)",
        "m/s, rad/s",
        &[
            Series::line("v (m/s)", cmd(|c| c.v_m_s), PALETTE[0]),
            Series::line("omega (rad/s)", cmd(|c| c.omega_rad_s), PALETTE[1]),
        ],
        false,
        false,
    )?;
    Ok(())
}

/// `feature_error.png`: step 3's `D`, relative to the desired features' norm.
fn plot_feature_error(valid: &Valid<'_>, out: &Path) -> Result<()> {
    let d: Vec<(f64, f64)> = valid
        .iter()
        .filter(|(_, m)| m.feature_error_defined.is_true() && m.desired_norm_sq_m2 > 0.0)
        .map(|(t, m)| (*t, m.d_m2 / m.desired_norm_sq_m2))
        .collect();
    chart(
        &out.join("feature_error.png"),
        "Step 3's D / sum |p_d|^2",
        "t (s)",
        "",
        &[Series::line("D / sum |p_d|^2", d, PALETTE[2])],
        false,
        false,
    )?;
    Ok(())
}

/// `features.png`: the feature tracks in the image, every fifth frame.
fn plot_feature_tracks(valid: &Valid<'_>, out: &Path) -> Result<()> {
    let mut tracks = Vec::new();
    for (i, (_, m)) in valid.iter().enumerate().step_by(5) {
        let pts = m.features_px[..m.feature_count as usize]
            .iter()
            .map(|p| (f64::from(p[0]), f64::from(p[1])))
            .collect();
        tracks.push(Series::dots(
            if i == 0 {
                "corners, every 5th frame".to_string()
            } else {
                String::new()
            },
            pts,
            PALETTE[i / 5 % PALETTE.len()],
        ));
    }
    chart(
        &out.join("features.png"),
        "Feature tracks in the image",
        "u (px)",
        "v (px)",
        &tracks,
        false,
        true,
    )?;
    Ok(())
}

/// `latency.png`: the end-to-end latency histogram; the per-stage latency.
fn plot_latency(rec: &Recording, out: &Path) -> Result<crate::latency::StageLatency> {
    let mut latency = crate::latency::StageLatency::new();
    let mut e2e_ms = Vec::new();
    let mut last_capture = 0;
    for (_, s) in &rec.states {
        latency.record(&s.frame_stamps);
        let st = s.frame_stamps;
        if st.capture_ns != 0 && st.drive_applied_ns != 0 && st.capture_ns != last_capture {
            last_capture = st.capture_ns;
            e2e_ms.push(st.drive_applied_ns.saturating_sub(st.capture_ns) as f64 * 1e-6);
        }
    }
    let bins = 40;
    let max_ms = e2e_ms.iter().copied().fold(0.0, f64::max).max(1e-3);
    let mut counts = vec![0u32; bins];
    for v in &e2e_ms {
        counts[((v / max_ms * bins as f64) as usize).min(bins - 1)] += 1;
    }
    let hist: Vec<(f64, f64)> = counts
        .iter()
        .enumerate()
        .flat_map(|(i, c)| {
            [
                (i as f64 * max_ms / bins as f64, f64::from(*c)),
                ((i + 1) as f64 * max_ms / bins as f64, f64::from(*c)),
            ]
        })
        .collect();
    chart(
        &out.join("latency.png"),
        "End-to-end latency, capture to drive",
        "ms",
        "frames",
        &[Series::line("frames", hist, PALETTE[4])],
        false,
        false,
    )?;
    Ok(latency)
}

/// `report.md`: the run's figures and the plots.
fn markdown(
    mcap_path: &Path,
    rec: &Recording,
    valid_count: usize,
    latency: &crate::latency::StageLatency,
) -> String {
    let last = rec
        .states
        .last()
        .map(|(_, s)| s.true_pose)
        .unwrap_or_default();
    let duration = rec.states.last().map_or(0.0, |(t, _)| *t);
    let mut md = String::new();
    let _ = writeln!(md, "# Run report: {}\n", mcap_path.display());
    let _ = writeln!(md, "- duration {duration:.1} s; {} frames, {} measurements ({} valid), {} commands, {} drive states", rec.frame_count, rec.measurements.len(), valid_count, rec.commands.len(), rec.states.len());
    let _ = writeln!(md, "- final pose ({:.3} m, {:.3} m, {:.2} deg): {:.1} cm from the goal, heading error {:.3} deg", last.x_m, last.y_m, last.theta_rad.to_degrees(), last.x_m.hypot(last.y_m) * 100.0, (last.theta_rad.to_degrees() - 90.0).abs());
    match crate::rest_time::rest_to_convergence(rec) {
        Some((rest_s, converged_s)) => {
            let _ = writeln!(md, "- at rest within {:.0} cm and {:.0} deg of the goal, convergence declared {:.2} s later", 100.0 * crate::rest_time::REST_POSITION_TOLERANCE_M, crate::rest_time::REST_HEADING_TOLERANCE_DEG, converged_s - rest_s);
        }
        None => {
            let _ = writeln!(md, "- convergence not declared with the robot at rest within {:.0} cm and {:.0} deg of the goal", 100.0 * crate::rest_time::REST_POSITION_TOLERANCE_M, crate::rest_time::REST_HEADING_TOLERANCE_DEG);
        }
    }
    let mut method_counts = String::new();
    for method in MeasurementMethod::ALL {
        let n = rec
            .measurements
            .iter()
            .filter(|(_, m)| method_of(m) == method)
            .count();
        let _ = write!(
            method_counts,
            "{}{} {n}",
            if method_counts.is_empty() { "" } else { ", " },
            method.name()
        );
    }
    let _ = writeln!(md, "- measurements by method: {method_counts}");
    let _ = writeln!(
        md,
        "\n| stage | frames | p50 (ms) | p99 (ms) | max (ms) |\n|---|---|---|---|---|"
    );
    for f in latency.figures() {
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.2} | {:.2} |",
            f.stage, f.count, f.p50_ms, f.p99_ms, f.max_ms
        );
    }
    let _ = writeln!(
        md,
        "\nEach stage runs between two stamps of the first command computed from each frame:\n\n| stage | from | to | holds |\n|---|---|---|---|"
    );
    for stage in &crate::latency::STAGES {
        let _ = writeln!(
            md,
            "| {} | `{}` | `{}` | {} |",
            stage.name, stage.from, stage.to, stage.holds
        );
    }
    let _ = writeln!(md, "\n![trajectory](trajectory.png)\n![epipoles](epipoles.png)\n![method](method.png)\n![velocity](velocity.png)\n![feature error](feature_error.png)\n![features](features.png)\n![latency](latency.png)");
    md
}
