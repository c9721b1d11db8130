//! `vservo repro`: the paper's Tables 1-2 and Figs 6-15 from the simulator.

use crate::plots::{chart, Series, PALETTE};
use anyhow::{Context, Result};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use vs_geometry::{Pose2, DESIRED_POSE};
use vs_laws::{CosSignSource, Strategy};
use vs_sim::{simulate, RunResult, RunSummary, Scenario, TABLE1_STARTS};

/// The paper's Table 1: final configuration and time per start, ([6], three-step).
const PAPER_TABLE1: [(&str, &str); 3] = [
    (
        "(0.0316, -0.1384, 0.5013pi), 26.9 s",
        "(0.1114, -0.0227, 0.4999pi), 11.9 s",
    ),
    (
        "(-0.0360, 20.2318, 0.5021pi), 30 s",
        "(0.0394, 0.0148, 0.5013pi), 12.2 s",
    ),
    (
        "(-0.0358, 139.0497, 0.5004pi), 30 s",
        "(0.0392, 0.0411, 0.5013pi), 9.7 s",
    ),
];

/// The paper's Table 2 distances, m, for theta = 120, 115, ..., 55 degrees: ([6], three-step).
const PAPER_TABLE2: [(f64, f64); 14] = [
    (4.0272, 4.1498),
    (4.0250, 4.1498),
    (4.0188, 4.1498),
    (4.0213, 4.1498),
    (4.0271, 4.1498),
    (4.0224, 4.1498),
    (4.1498, 4.1498),
    (5.4232, 4.1498),
    (7.2354, 4.1498),
    (9.1564, 4.1498),
    (18.398, 4.1498),
    (28.657, 4.1498),
    (71.493, 4.1498),
    (184.77, 4.1498),
];

/// Position of the Table 2 starts, metres. The paper does not say where its Table 2
/// starts were; every start in its simulation section is at `(1, 1, .)`, its [6]
/// column at 90 degrees equals its three-step column (from 90 degrees the two schemes
/// coincide), and from `(1, 1, pi/2)` the paper's step 2 gives the table's 4.1498 m to
/// within 3%.
pub const TABLE2_POSITION_M: (f64, f64) = (1.0, 1.0);

/// The first reproduction's guess at the Table 2 start, kept as a second, labelled
/// table: 4.12 m from the goal, near the paper's 4.15 m SIC distance.
pub const TABLE2_SECOND_POSITION_M: (f64, f64) = (1.0, 4.0);

/// The Table 2 columns: strategy, and where eq. (18)'s sign comes from.
const TABLE2_COLUMNS: [(Strategy, CosSignSource); 4] = [
    (Strategy::Baseline, CosSignSource::Cheirality),
    (Strategy::Baseline, CosSignSource::EpipoleProduct),
    (Strategy::ThreeStepPaperGains, CosSignSource::Cheirality),
    (Strategy::ThreeStep, CosSignSource::Cheirality),
];

#[derive(Serialize)]
struct Table2Row {
    strategy: Strategy,
    /// Where step 2's eq. (18) sign came from.
    cos_sign: CosSignSource,
    theta_deg: f64,
    sic_distance_m: Option<f64>,
    /// Distance to the goal when the run ended, metres: where a run that never
    /// reached step 3 had got to.
    end_distance_m: f64,
    converged: bool,
    min_fov_margin_deg: f64,
}

#[derive(Serialize)]
struct Results<'a> {
    /// How the runs were made (scene, camera, limits, and the tuned controller).
    scenario: &'a Scenario,
    /// The scene's region and seed: one scene for every strategy and start.
    scene_region_m: vs_geometry::scene::Region,
    scene_seed: u64,
    /// The controller of each strategy (the paper's gains, the tuned laws, ref. [6]).
    controls: Vec<vs_laws::ControlConfig>,
    table1: Vec<&'a RunSummary>,
    table2: Vec<Table2Row>,
    table2_initial_position_m: [f64; 2],
    /// The same from the first reproduction's start, `(1, 4)`.
    table2_second: Vec<Table2Row>,
    table2_second_initial_position_m: [f64; 2],
}

/// The Table 1 strategies, in the order of the table.
const TABLE1_STRATEGIES: [Strategy; 4] = [
    Strategy::ThreeStepPaperGains,
    Strategy::ThreeStep,
    Strategy::ThreeStepReverse,
    Strategy::Baseline,
];

/// Table runs follow the paper's simulation: features are measured wherever they are
/// in front of the camera, and the field-of-view margin is reported, not enforced.
/// 300 s leaves the proportional-only baseline time to finish its slow step 3.
fn paper_mode(strategy: Strategy) -> Result<Scenario> {
    let mut sc = Scenario::paper(strategy).context("build the default scene")?;
    sc.sim.enforce_fov = false;
    sc.sim.max_time_s = 300.0;
    Ok(sc)
}

/// Runs everything and writes `out/results.json`, `out/tables.md` and the figures.
pub fn run(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("create {}", out.display()))?;
    let mut table1_runs: Vec<RunResult> = Vec::new();
    for strategy in TABLE1_STRATEGIES {
        let sc = paper_mode(strategy)?;
        for start in TABLE1_STARTS {
            tracing::info!(%strategy, ?start, "table 1 run");
            table1_runs.push(simulate(&sc, start).context("table 1 run")?);
        }
    }
    let table2 = table2_runs(TABLE2_POSITION_M)?;
    let table2_second = table2_runs(TABLE2_SECOND_POSITION_M)?;
    let scenario = paper_mode(Strategy::ThreeStep)?;
    let results = Results {
        scenario: &scenario,
        scene_region_m: vs_sim::PAPER_SCENE_REGION,
        scene_seed: vs_sim::PAPER_SCENE_SEED,
        controls: TABLE1_STRATEGIES
            .iter()
            .map(|s| vs_laws::ControlConfig::for_strategy(*s))
            .collect(),
        table1: table1_runs.iter().map(|r| &r.summary).collect(),
        table2,
        table2_initial_position_m: [TABLE2_POSITION_M.0, TABLE2_POSITION_M.1],
        table2_second,
        table2_second_initial_position_m: [TABLE2_SECOND_POSITION_M.0, TABLE2_SECOND_POSITION_M.1],
    };
    let json_path = out.join("results.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(&results)? + "\n")
        .with_context(|| format!("write {}", json_path.display()))?;
    let md_path = out.join("tables.md");
    std::fs::write(&md_path, tables_markdown(&results))
        .with_context(|| format!("write {}", md_path.display()))?;
    figures(out, &table1_runs, &scenario).context("draw figures")?;
    print!("{}", tables_markdown(&results));
    eprintln!(
        "wrote {}, {} and figures to {}",
        json_path.display(),
        md_path.display(),
        out.display()
    );
    Ok(())
}

/// Table 2 from `(x, y, theta)` for theta = 120, 115, ..., 55 degrees, every column.
fn table2_runs(position_m: (f64, f64)) -> Result<Vec<Table2Row>> {
    let mut rows = Vec::new();
    for (strategy, cos_sign) in TABLE2_COLUMNS {
        let mut sc = paper_mode(strategy)?;
        sc.sim.record = false;
        sc.control.step2.cos_sign = cos_sign;
        for theta_deg in (0..14).map(|i| 120.0 - 5.0 * f64::from(i)) {
            let start = Pose2::new(position_m.0, position_m.1, theta_deg.to_radians());
            let r = simulate(&sc, start).context("table 2 run")?.summary;
            rows.push(Table2Row {
                strategy,
                cos_sign,
                theta_deg,
                sic_distance_m: r.sic_distance_m,
                end_distance_m: r.position_error_m,
                converged: r.converged,
                min_fov_margin_deg: r.min_fov_margin_deg,
            });
        }
    }
    Ok(rows)
}

fn pose_text(p: &[f64; 3]) -> String {
    format!(
        "({:.4}, {:.4}, {:.4}pi)",
        p[0],
        p[1],
        p[2] / std::f64::consts::PI
    )
}

fn tables_markdown(r: &Results<'_>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Reproduction of the paper's Tables 1-2\n");
    let _ = writeln!(s, "Generated by `vservo repro`. Exact features, default scenario (`results.json` has every parameter). Features are measured wherever they are in front of the camera, as in the paper's simulation; `FOV margin` is the smallest angle by which any feature stayed inside a 640x480, 120-degree view (negative: a real camera would have lost it).\n");
    let _ = writeln!(s, "## Table 1: final configuration\n");
    let _ = writeln!(s, "| strategy | initial | final | time (s) | converged | position error (m) | heading error (deg) | path (m) | FOV margin (deg) | steps 1/2/3 (s) | paper |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.table1 {
        let idx = TABLE1_STARTS
            .iter()
            .position(|p| {
                (p.x_m - row.initial[0]).abs() < 1e-9 && (p.theta_rad - row.initial[2]).abs() < 1e-9
            })
            .unwrap_or(0);
        let paper = if row.strategy == Strategy::Baseline {
            PAPER_TABLE1[idx].0
        } else {
            PAPER_TABLE1[idx].1
        };
        let d = row.step_durations_s;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.1} | {} | {:.4} | {:.3} | {:.2} | {:.1} | {:.1}/{:.1}/{:.1} | {} |",
            row.strategy,
            pose_text(&row.initial),
            pose_text(&row.r#final),
            row.time_s,
            if row.converged { "yes" } else { "no" },
            row.position_error_m,
            row.heading_error_rad.to_degrees(),
            row.path_length_m,
            row.min_fov_margin_deg,
            d[0],
            d[1],
            d[2],
            paper
        );
    }
    table2_markdown(
        &mut s,
        "Table 2: distance from the second intermediate configuration (SIC) to the goal",
        &r.table2,
        r.table2_initial_position_m,
    );
    table2_markdown(
        &mut s,
        "Table 2 from the first reproduction's start",
        &r.table2_second,
        r.table2_second_initial_position_m,
    );
    s
}

fn table2_markdown(s: &mut String, title: &str, rows: &[Table2Row], position_m: [f64; 2]) {
    let _ = writeln!(s, "\n## {title}\n");
    let _ = writeln!(s, "Starts at ({}, {}) m with heading theta; `never (d m)`: step 3 was never reached, and the run ended `d` m from the goal (300 s, or the robot stopped).\n", position_m[0], position_m[1]);
    let _ = writeln!(s, "`baseline, eq. 18 as printed` takes step 2's sign from `sign(e_au e_du)`; the other columns from cheirality.\n");
    let _ = writeln!(s, "| theta (deg) | baseline SIC (m) | baseline, eq. 18 as printed (m) | three-step, paper gains (m) | three-step, tuned (m) | paper [6] (m) | paper three-step (m) |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    let fmt = |t: &Table2Row| {
        t.sic_distance_m
            .map_or(format!("never ({:.1} m)", t.end_distance_m), |d| {
                format!("{d:.4}")
            })
    };
    let column = |(strategy, cos_sign): (Strategy, CosSignSource)| {
        rows.iter()
            .filter(move |t| t.strategy == strategy && t.cos_sign == cos_sign)
    };
    let table = column(TABLE2_COLUMNS[0])
        .zip(column(TABLE2_COLUMNS[1]))
        .zip(column(TABLE2_COLUMNS[2]))
        .zip(column(TABLE2_COLUMNS[3]));
    for (i, (((base, literal), paper_gains), tuned)) in table.enumerate() {
        let _ = writeln!(
            s,
            "| {:.0} | {} | {} | {} | {} | {} | {} |",
            tuned.theta_deg,
            fmt(base),
            fmt(literal),
            fmt(paper_gains),
            fmt(tuned),
            PAPER_TABLE2[i].0,
            PAPER_TABLE2[i].1
        );
    }
}

fn step_color(step: u8) -> plotters::style::RGBColor {
    match step {
        1 => PALETTE[1],
        2 => PALETTE[0],
        _ => PALETTE[2],
    }
}

fn figures(out: &Path, runs: &[RunResult], scenario: &Scenario) -> Result<()> {
    let by = |s: Strategy| -> Vec<&RunResult> {
        runs.iter().filter(|r| r.summary.strategy == s).collect()
    };
    let f = FigureRuns {
        all: runs,
        three: by(Strategy::ThreeStep),
        base: by(Strategy::Baseline),
        paper_gains: by(Strategy::ThreeStepPaperGains),
        scenario,
    };
    fig_trajectories(out, &f)?;
    fig_reverse_trajectories(out, &f)?;
    fig_step1_omega(out, &f)?;
    fig_step2_epipoles_and_velocities(out, &f)?;
    fig_step3_distance(out, &f)?;
    fig_against_baseline(out, &f)?;
    fig_feature_motion(out, &f)?;
    Ok(())
}

/// The runs the figures compare, by strategy.
struct FigureRuns<'a> {
    all: &'a [RunResult],
    three: Vec<&'a RunResult>,
    base: Vec<&'a RunResult>,
    paper_gains: Vec<&'a RunResult>,
    scenario: &'a Scenario,
}

impl FigureRuns<'_> {
    /// The three-step run from the second Table 1 start, (2, 1, 0.3 pi).
    fn second_start(&self) -> Result<&RunResult> {
        self.three
            .get(1)
            .copied()
            .context("three-step run from the second start")
    }
}

/// Figs 6, 8, 10: trajectories, coloured by step.
fn fig_trajectories(out: &Path, f: &FigureRuns<'_>) -> Result<()> {
    let three = &f.three;
    let mut series = step_dots(three.iter().copied());
    series.push(Series::dots(
        "starts",
        TABLE1_STARTS.iter().map(|p| (p.x_m, p.y_m)).collect(),
        PALETTE[3],
    ));
    series.push(Series::dots(
        "goal (DC)",
        vec![(DESIRED_POSE.x_m, DESIRED_POSE.y_m)],
        plotters::style::RGBColor(0, 0, 0),
    ));
    chart(
        &out.join("fig06_08_10_trajectories.png"),
        "Three-step trajectories from the Table 1 starts",
        "x (m)",
        "y (m)",
        &series,
        true,
        false,
    )?;
    Ok(())
}

/// The reversing step 2 from the same starts.
fn fig_reverse_trajectories(out: &Path, f: &FigureRuns<'_>) -> Result<()> {
    let runs = f.all;
    let mut series = step_dots(
        runs.iter()
            .filter(|r| r.summary.strategy == Strategy::ThreeStepReverse),
    );
    series.push(Series::dots(
        "goal (DC)",
        vec![(DESIRED_POSE.x_m, DESIRED_POSE.y_m)],
        plotters::style::RGBColor(0, 0, 0),
    ));
    chart(
        &out.join("reverse_trajectories.png"),
        "three-step-reverse trajectories from the Table 1 starts",
        "x (m)",
        "y (m)",
        &series,
        true,
        false,
    )?;
    Ok(())
}

/// Fig 7: omega during step 1.
fn fig_step1_omega(out: &Path, f: &FigureRuns<'_>) -> Result<()> {
    let three = &f.three;
    let series: Vec<Series> = three
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Series::line(
                start_label(r),
                r.trajectory
                    .iter()
                    .filter(|s| s.phase.step() == 1)
                    .map(|s| (s.t_s, s.command.omega_rad_s))
                    .collect(),
                PALETTE[i],
            )
        })
        .collect();
    chart(
        &out.join("fig07_step1_omega.png"),
        "Step 1: angular velocity",
        "t (s)",
        "omega (rad/s)",
        &series,
        false,
        false,
    )?;
    Ok(())
}

/// Fig 9: epipoles and velocities during step 2, start (2, 1, 0.3pi).
fn fig_step2_epipoles_and_velocities(out: &Path, f: &FigureRuns<'_>) -> Result<()> {
    let r = f.second_start()?;
    let step2: Vec<_> = r
        .trajectory
        .iter()
        .filter(|s| s.phase.step() == 2)
        .collect();
    let ep = |f: fn(&vs_geometry::Epipoles) -> f64| {
        step2
            .iter()
            .filter_map(|s| s.epipoles_true.map(|e| (s.t_s, f(&e))))
            .collect::<Vec<_>>()
    };
    chart(
        &out.join("fig09a_step2_epipoles.png"),
        "Step 2: epipoles from (2, 1, 0.3pi)",
        "t (s)",
        "epipole (m, f = 0.04 m)",
        &[
            Series::line("e_au", ep(|e| e.e_au_m), PALETTE[0]),
            Series::line("e_du", ep(|e| e.e_du_m), PALETTE[1]),
        ],
        false,
        false,
    )?;
    chart(
        &out.join("fig09b_step2_velocities.png"),
        "Step 2: commanded velocities from (2, 1, 0.3pi)",
        "t (s)",
        "v (m/s), omega (rad/s)",
        &[
            Series::line(
                "v",
                step2.iter().map(|s| (s.t_s, s.command.v_m_s)).collect(),
                PALETTE[0],
            ),
            Series::line(
                "omega",
                step2
                    .iter()
                    .map(|s| (s.t_s, s.command.omega_rad_s))
                    .collect(),
                PALETTE[1],
            ),
        ],
        false,
        false,
    )?;
    Ok(())
}

/// Fig 11: distance to the goal during step 3.
fn fig_step3_distance(out: &Path, f: &FigureRuns<'_>) -> Result<()> {
    let three = &f.three;
    let series: Vec<Series> = three
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Series::line(
                start_label(r),
                r.trajectory
                    .iter()
                    .filter(|s| s.phase.step() == 3)
                    .map(|s| (s.t_s, s.pose.distance_to_origin_m()))
                    .collect(),
                PALETTE[i],
            )
        })
        .collect();
    chart(
        &out.join("fig11_step3_distance.png"),
        "Step 3: distance to the goal",
        "t (s)",
        "distance (m)",
        &series,
        false,
        false,
    )?;
    Ok(())
}

/// Figs 12-13: three-step against the baseline from (2, 1, 0.3pi).
fn fig_against_baseline(out: &Path, f: &FigureRuns<'_>) -> Result<()> {
    let r = f.second_start()?;
    let base = &f.base;
    let paper_gains = &f.paper_gains;
    let b = base.get(1).context("baseline run from the second start")?;
    let p = paper_gains
        .get(1)
        .context("paper-gains run from the second start")?;
    let path = |r: &RunResult| {
        r.trajectory
            .iter()
            .step_by(10)
            .map(|s| (s.pose.x_m, s.pose.y_m))
            .collect::<Vec<_>>()
    };
    chart(
        &out.join("fig12_trajectory_comparison.png"),
        "Trajectories from (2, 1, 0.3pi)",
        "x (m)",
        "y (m)",
        &[
            Series::line("three-step, tuned", path(r), PALETTE[0]),
            Series::line("three-step, paper gains", path(p), PALETTE[2]),
            Series::line("baseline [6]", path(b), PALETTE[1]),
        ],
        true,
        false,
    )?;
    let dist = |r: &RunResult| {
        r.trajectory
            .iter()
            .map(|s| (s.t_s, s.pose.distance_to_origin_m()))
            .collect::<Vec<_>>()
    };
    chart(
        &out.join("fig13_distance_comparison.png"),
        "Distance to the goal from (2, 1, 0.3pi)",
        "t (s)",
        "distance (m)",
        &[
            Series::line("three-step, tuned", dist(r), PALETTE[0]),
            Series::line("three-step, paper gains", dist(p), PALETTE[2]),
            Series::line("baseline [6]", dist(b), PALETTE[1]),
        ],
        false,
        false,
    )?;
    Ok(())
}

/// Figs 14-15: feature motion in the image.
fn fig_feature_motion(out: &Path, f: &FigureRuns<'_>) -> Result<()> {
    let r = f.second_start()?;
    let scenario = f.scenario;
    let cam = &scenario.camera;
    let mut series = Vec::new();
    for step in 1..=3u8 {
        let pts: Vec<(f64, f64)> = r
            .frames
            .iter()
            .filter(|f| f.step == step)
            .flat_map(|f| f.points_px.iter().map(|p| (p[0], p[1])))
            .collect();
        series.push(Series::dots(format!("step {step}"), pts, step_color(step)));
    }
    let desired: Vec<(f64, f64)> = scenario
        .scene
        .points
        .iter()
        .filter_map(|p| cam.project_px(&DESIRED_POSE.camera_from_world(p)))
        .map(|q| (q.x, q.y))
        .collect();
    series.push(Series::dots(
        "desired",
        desired,
        plotters::style::RGBColor(0, 0, 0),
    ));
    let border = vec![
        (0.0, 0.0),
        (f64::from(cam.width_px) - 1.0, 0.0),
        (
            f64::from(cam.width_px) - 1.0,
            f64::from(cam.height_px) - 1.0,
        ),
        (0.0, f64::from(cam.height_px) - 1.0),
        (0.0, 0.0),
    ];
    series.push(Series::line(
        "image border",
        border,
        plotters::style::RGBColor(120, 120, 120),
    ));
    chart(
        &out.join("fig14_15_feature_motion.png"),
        "Feature motion in the image from (2, 1, 0.3pi)",
        "u (px)",
        "v (px)",
        &series,
        true,
        true,
    )?;
    Ok(())
}

/// The runs' positions as dots, one series per step (every tenth sample).
fn step_dots<'a>(runs: impl Iterator<Item = &'a RunResult> + Clone) -> Vec<Series> {
    (1..=3u8)
        .map(|step| {
            let pts: Vec<(f64, f64)> = runs
                .clone()
                .flat_map(|r| {
                    r.trajectory
                        .iter()
                        .step_by(10)
                        .filter(|s| s.phase.step() == step)
                        .map(|s| (s.pose.x_m, s.pose.y_m))
                })
                .collect();
            Series::dots(format!("step {step}"), pts, step_color(step))
        })
        .collect()
}

fn start_label(r: &RunResult) -> String {
    format!(
        "start ({:.0}, {:.0}, {:.1}pi)",
        r.summary.initial[0],
        r.summary.initial[1],
        r.summary.initial[2] / std::f64::consts::PI
    )
}
