//! `vs-link`: the link process of one host. It opens a Zenoh session with the
//! endpoints of `[link]`, starts one relay thread per crossing service, probes the
//! peer's clock, and from its main loop beats to the supervisor and publishes the
//! link's status (`vs/link/status`). A relay that fails ends the process, so the
//! supervisor restarts it.

use anyhow::{anyhow, bail, Context, Result};
use clap::Parser;
use serde::Deserialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;
use vs_deployment::{
    announce_ready, init_logging, CrossingService, IceoryxConfig, InvalidKey, LinkConfig, Validate,
};
use vs_ipc_types::services::{open_link_status, process_node};
use vs_ipc_types::{
    monotonic_ns, DriveState, EpipoleMeasurement, HeartbeatSender, ProcessRole, TickCounts,
    VelocityCommand,
};
use vs_link::link_state::LinkState;
use vs_link::relay::{self, RelayContext};
use vs_link::{peer, session_config};
use zenoh::Wait;

#[derive(Parser)]
#[command(
    name = "vs-link",
    about = "Link process: named iceoryx2 services to and from another host over Zenoh"
)]
struct Args {
    /// Deployment file with a `[link]` section.
    #[arg(long)]
    config: PathBuf,
    /// iceoryx2 resource prefix, overriding `[iceoryx] prefix`.
    #[arg(long)]
    prefix: Option<String>,
    /// Log one JSON object per line.
    #[arg(long)]
    log_json: bool,
}

/// What the link reads from the deployment file.
#[derive(Debug, Clone, Deserialize)]
struct LinkFile {
    #[serde(default)]
    iceoryx: IceoryxConfig,
    link: Option<LinkConfig>,
}

impl Validate for LinkFile {
    fn validate(&self) -> Result<(), InvalidKey> {
        match &self.link {
            Some(l) => l.validate(),
            None => Err(InvalidKey::new("link", "vs-link needs a [link] section")),
        }
    }
}

/// The status is published this often, and at once when the peer comes or goes.
const STATUS_PERIOD_NS: u64 = 100_000_000;

fn spawn(
    name: String,
    f: impl FnOnce() -> Result<()> + Send + 'static,
) -> Result<JoinHandle<Result<()>>> {
    std::thread::Builder::new()
        .name(name.clone())
        .spawn(f)
        .with_context(|| format!("start thread {name}"))
}

fn relay_thread(
    service: CrossingService,
    sending: bool,
    ctx: RelayContext,
) -> Result<JoinHandle<Result<()>>> {
    let way = if sending { "send" } else { "recv" };
    let name = format!("{way}-{}", service.name());
    match (service, sending) {
        (CrossingService::EpipoleMeasurements, true) => {
            spawn(name, move || relay::send::<EpipoleMeasurement>(ctx))
        }
        (CrossingService::EpipoleMeasurements, false) => {
            spawn(name, move || relay::receive::<EpipoleMeasurement>(ctx))
        }
        (CrossingService::VelocityCommands, true) => {
            spawn(name, move || relay::send::<VelocityCommand>(ctx))
        }
        (CrossingService::VelocityCommands, false) => {
            spawn(name, move || relay::receive::<VelocityCommand>(ctx))
        }
        (CrossingService::DriveState, true) => spawn(name, move || relay::send::<DriveState>(ctx)),
        (CrossingService::DriveState, false) => {
            spawn(name, move || relay::receive::<DriveState>(ctx))
        }
    }
}

fn clock_probe_thread(link: &LinkConfig, ctx: RelayContext) -> Result<JoinHandle<Result<()>>> {
    let peer = link.peer.clone();
    let period = Duration::from_millis(link.clock_probe_ms);
    let max_rtt = Duration::from_millis(link.clock_max_rtt_ms);
    spawn("clock-probe".into(), move || {
        peer::probe_clock(ctx, &peer, period, max_rtt)
    })
}

fn main() -> Result<()> {
    let args = Args::parse();
    init_logging(args.log_json);
    vs_ipc_types::shutdown::install()?;
    let file: LinkFile = vs_deployment::load(&args.config)?;
    let link = file.link.clone().context("[link]")?;
    let prefix = args.prefix.unwrap_or(file.iceoryx.prefix);
    let node = process_node(&prefix).context("join the deployment's shared memory")?;
    let mut heartbeat = HeartbeatSender::new(&node, ProcessRole::Link).map_err(|e| anyhow!(e))?;
    let status = open_link_status(&node)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("publish the link status: {e:?}"))?;

    let zenoh_config = session_config::zenoh_config(&link)?;
    let session = zenoh::open(zenoh_config).wait().map_err(|e| {
        anyhow!(
            "open the Zenoh session (listen {:?}, connect {:?}): {e}",
            link.listen,
            link.connect
        )
    })?;
    let ctx = RelayContext {
        prefix: prefix.clone(),
        session: session.clone(),
        state: Arc::new(LinkState::new(link.clock_max_rtt_ms * 1_000_000)),
        stop: Arc::new(AtomicBool::new(false)),
    };
    let _peer = peer::watch(&ctx, &link.host, &link.peer)?;
    let mut threads = Vec::new();
    for s in &link.send {
        threads.push(relay_thread(*s, true, ctx.clone())?);
    }
    for s in &link.receive {
        threads.push(relay_thread(*s, false, ctx.clone())?);
    }
    threads.push(clock_probe_thread(&link, ctx.clone())?);
    session_config::log_protection(&link);
    tracing::info!(host = %link.host, peer = %link.peer, listen = ?link.listen, connect = ?link.connect, send = ?link.send, receive = ?link.receive, "link up");
    announce_ready();

    let mut next_status_ns = 0;
    let mut failure = None;
    while vs_ipc_types::shutdown::sleep(&node, Duration::from_millis(10)) {
        heartbeat
            .beat_if_due(TickCounts::default())
            .map_err(|e| anyhow!(e))?;
        let now = monotonic_ns();
        if ctx.state.take_changed() || now >= next_status_ns {
            next_status_ns = now + STATUS_PERIOD_NS;
            status
                .send_copy(ctx.state.status(now))
                .map_err(|e| anyhow!("publish the link status: {e:?}"))?;
        }
        if let Some(i) = threads.iter().position(|t| t.is_finished()) {
            let t = threads.swap_remove(i);
            let name = t.thread().name().unwrap_or("?").to_string();
            failure = Some(match t.join() {
                Ok(Ok(())) => anyhow!("thread {name} ended"),
                Ok(Err(e)) => e.context(format!("thread {name}")),
                Err(_) => anyhow!("thread {name} panicked"),
            });
            break;
        }
    }
    ctx.stop.store(true, Ordering::SeqCst);
    for t in threads {
        let _ = t.join();
    }
    let last = ctx.state.status(monotonic_ns());
    tracing::info!(
        sent = last.sent,
        received = last.received,
        peer_losses = last.peer_losses,
        "link stopped"
    );
    if let Err(e) = session.close().wait() {
        tracing::warn!(error = %e, "close the Zenoh session");
    }
    if let Some(e) = failure {
        bail!(e);
    }
    Ok(())
}
