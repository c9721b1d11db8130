//! `[control]` of the deployment file.

use serde::{Deserialize, Serialize};
use vs_deployment::{check_range, InvalidKey, ProcessFile, SceneConfig, Section};
use vs_laws::config::ControlConfig;

/// `[control]`: the loop rate, and the laws (`[control.law]`, every key of
/// [`ControlConfig`], each defaulting to [`ControlConfig::default`], the tuned
/// three-step's value). `strategy` there selects the law, not a preset of its gains:
/// `three-step-paper-gains` or `baseline` in a file run with the keys given and the
/// tuned defaults for the rest (`vs-control --strategy` takes the whole preset).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlProcessConfig {
    /// Loop rate, Hz. Default 200; at most 1000.
    pub rate_hz: f64,
    /// No drive state for this long: hold, ms. Default 50 (five of the drive's 10 ms
    /// state periods: short, since the laws integrate the commanded velocity until
    /// then, and long enough for a busy machine's scheduling). A drive that is frozen or gone executes nothing, and the laws'
    /// internal states (the adaptive distance estimate `d_hat`, eq. 27; step 3's
    /// integral) would otherwise integrate commands that never move the robot.
    pub drive_state_timeout_ms: u64,
    /// The controller. For the ref. [6] baseline set `strategy = "baseline"`,
    /// `step3.g_i = 0` (its step 3 is proportional only) and the paper's gains
    /// ([`ControlConfig::paper_gains`] lists the keys).
    pub law: ControlConfig,
}

impl Default for ControlProcessConfig {
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            drive_state_timeout_ms: 50,
            law: ControlConfig::default(),
        }
    }
}

impl ControlProcessConfig {
    /// The loop period: what the control process sleeps and passes to
    /// [`Controller::tick`](vs_laws::Controller::tick) (rounded to whole nanoseconds,
    /// as `Duration` holds it, so that a replay ticks with the same `dt` bit for bit).
    pub fn tick_period(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(1.0 / self.rate_hz)
    }

    /// The `dt` a command is computed with, s: the time since the previous command
    /// (`previous_ns`, its `control_out_ns`), since control computes one on every
    /// tick and, at once, on every measurement; one [`Self::tick_period`] for the
    /// first command; at most five periods, so that a process that was frozen does not
    /// integrate the whole freeze into the laws' states (it holds then anyway: the
    /// measurement is stale). One function for the process and for `vservo replay`,
    /// which recomputes it from the recorded stamps bit for bit.
    pub fn command_dt_s(&self, previous_ns: Option<u64>, now_ns: u64) -> f64 {
        let period = self.tick_period();
        match previous_ns {
            None => period.as_secs_f64(),
            Some(p) => {
                let elapsed = std::time::Duration::from_nanos(now_ns.saturating_sub(p));
                // At least a microsecond: a tick and a measurement in the same
                // microsecond still give a positive, finite dt.
                elapsed
                    .clamp(std::time::Duration::from_micros(1), 5 * period)
                    .as_secs_f64()
            }
        }
    }

    /// Checks the rate, the laws, and that the laws measure in the camera's units.
    pub fn validate(&self, scene: &SceneConfig) -> Result<(), InvalidKey> {
        check_range("control.rate_hz", self.rate_hz, 1.0, 1000.0)?;
        check_range(
            "control.drive_state_timeout_ms",
            self.drive_state_timeout_ms as f64,
            1.0,
            10_000.0,
        )?;
        self.law
            .validate()
            .map_err(|e| InvalidKey::new(format!("control.law.{}", e.key), e.reason))?;
        if self.law.strategy == vs_laws::Strategy::ThreeStepReverse {
            // Refused rather than run: from (2, 1, 0.3 pi) the pipeline sat in the
            // reversing step 2, turned and not backing, in 2 runs of 2 (vision does
            // not send the features' extent, and the cause is not established).
            return Err(InvalidKey::new(
                "control.law.strategy",
                "three-step-reverse runs in the simulator only (vservo simulate, sweep, repro); the pipeline does not support it yet",
            ));
        }
        if (self.law.focal_length_m - scene.camera.focal_length_m).abs() > 1e-12 {
            return Err(InvalidKey::new(
                "control.law.focal_length_m",
                format!(
                    "{} differs from scene.camera.focal_length_m = {}",
                    self.law.focal_length_m, scene.camera.focal_length_m
                ),
            ));
        }
        Ok(())
    }
}

/// The `control` process's view of the deployment file: `[iceoryx]`, `[scene]` and
/// `[control]`.
pub type ControlFile = ProcessFile<ControlProcessConfig>;

impl Section for ControlProcessConfig {
    const KEY: &'static str = "control";
    fn validate_in(&self, scene: &SceneConfig) -> Result<(), InvalidKey> {
        self.validate(scene)
    }
}
