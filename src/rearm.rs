//! `vservo rearm`: the operator's answer to a motor-board fault. After an emergency
//! stop, a motor fault or an over-current, the drive stays stopped, even once the
//! board's flag clears, until someone who has checked the robot says so.

use anyhow::{anyhow, Result};
use iceoryx2::prelude::*;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use vs_ipc_types::services::{config_with_prefix, open_drive_state, open_rearm_requests};
use vs_ipc_types::{monotonic_ns, DriveFault, MessageHeader, RearmRequest};

/// `vservo rearm`'s command line.
#[derive(Debug, Clone, clap::Args)]
pub struct RearmOptions {
    /// Deployment file (for its `[iceoryx] prefix`).
    #[arg(long, default_value = "configs/sim.toml")]
    pub config: PathBuf,
    /// iceoryx2 prefix, overriding `[iceoryx] prefix`.
    #[arg(long)]
    pub prefix: Option<String>,
    /// How long to wait for the drive's answer, s.
    #[arg(long, default_value_t = 2.0)]
    pub timeout_s: f64,
    /// The file with the run's session token: by default the one `vservo run` leaves
    /// for its prefix (`/tmp/vservo-run-PREFIX.token`); under systemd
    /// `/run/vservo/session.env`. A drive with a token re-arms only on a request
    /// that carries it.
    #[arg(long)]
    pub token_file: Option<PathBuf>,
}

/// The session token for the request: from `--token-file`, else the run's file for
/// `prefix`; 0 (no token) when neither names one, which only a drive started without
/// a token obeys.
fn session_token(opts: &RearmOptions, prefix: &str) -> Result<u64> {
    let (path, given) = match &opts.token_file {
        Some(p) => (p.clone(), true),
        None => (vs_ipc_types::session::token_file(prefix), false),
    };
    match std::fs::read_to_string(&path) {
        Ok(text) => vs_ipc_types::session::parse_token_file(&text)
            .map_err(|e| anyhow!("the session token in {}: {e}", path.display())),
        Err(e) if given || e.kind() != std::io::ErrorKind::NotFound => {
            Err(anyhow!("read the session token {}: {e}", path.display()))
        }
        Err(_) => {
            eprintln!(
                "no session token ({} does not exist): only a drive started without one obeys; under systemd give --token-file /run/vservo/session.env",
                path.display()
            );
            Ok(0)
        }
    }
}

/// The deployment file's `[iceoryx]` section; the rest is the processes' business.
#[derive(Debug, Default, serde::Deserialize)]
struct PrefixOnly {
    #[serde(default)]
    iceoryx: vs_deployment::IceoryxConfig,
}

impl vs_deployment::Validate for PrefixOnly {
    fn validate(&self) -> Result<(), vs_deployment::InvalidKey> {
        Ok(())
    }
}

/// Sends one re-arm request and waits for the drive's state; returns the exit code.
pub fn run(opts: &RearmOptions) -> Result<i32> {
    let prefix = match &opts.prefix {
        Some(p) => p.clone(),
        None => {
            let file: PrefixOnly = vs_deployment::load(&opts.config)?;
            file.iceoryx.prefix
        }
    };
    let session_token = session_token(opts, &prefix)?;
    let node = NodeBuilder::new()
        .config(&config_with_prefix(&prefix)?)
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("join prefix {prefix}: {e:?}"))?;
    let states = open_drive_state(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to drive state: {e:?}"))?;
    let requests = open_rearm_requests(&node)?
        .publisher_builder()
        .create()
        .map_err(|e| {
            anyhow!("publish re-arm requests (is another `vservo rearm` running?): {e:?}")
        })?;
    let mut header = MessageHeader::new(0);
    let sent_ns = monotonic_ns();
    header.stamps.control_out_ns = sent_ns;
    requests
        .send_copy(RearmRequest {
            header,
            session_token,
        })
        .map_err(|e| anyhow!("send re-arm request: {e:?}"))?;
    let until = Instant::now() + Duration::from_secs_f64(opts.timeout_s.max(0.1));
    let mut last = None;
    while Instant::now() < until {
        while let Some(s) = states
            .receive()
            .map_err(|e| anyhow!("receive drive state: {e:?}"))?
        {
            // A state from after the drive had time to act on the request.
            if s.published_ns > sent_ns + 5_000_000 {
                last = Some(s.fault);
            }
        }
        match last.map(|f| f.get()) {
            Some(Some(f)) if !f.blocks_commands() => {
                eprintln!("re-armed: the drive executes commands again ({f:?})");
                return Ok(0);
            }
            Some(Some(f)) if f != DriveFault::AwaitingRearm => {
                eprintln!("refused: the motor board still reports {f:?}; clear it first");
                return Ok(1);
            }
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    match last {
        Some(f) => eprintln!(
            "the drive still reports {f:?} after {:.1} s (a drive with a session token ignores a request without it: --token-file)",
            opts.timeout_s
        ),
        None => eprintln!("no drive state on prefix {prefix:?}: is the drive running?"),
    }
    Ok(1)
}
