//! `vs-link-stranger`: a host that is not the configured peer, for checking that a
//! deployment's link hears only its peer (docs/TWO_HOSTS.md, "Check it"). It connects
//! to a link endpoint (plaintext, or TLS with whatever certificate it is given, or
//! none), claims to be the vision PC (its liveliness token and clock answerer, with
//! its clock skewed), publishes measurements that would turn the robot, stamped fresh
//! in its skewed clock, at a given rate, and listens to everything the link sends.
//! At the end it prints a JSON report of what it put and what it heard.
//!
//! Run it only against your own robot, lifted or in a safe place.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use vs_deployment::CrossingService;
use vs_ipc_types::{
    monotonic_ns, EpipoleMeasurement, MeasurementMethod, MessageHeader, StageStamps, WireBool,
};
use vs_link::crossing::{alive_key, clock_key, data_key, encode, fingerprint, KEY_ROOT};
use zenoh::Wait;

#[derive(Parser)]
#[command(
    name = "vs-link-stranger",
    about = "A host that is not the link's configured peer: puts forged measurements and answers clock probes, and reports what it heard"
)]
struct Args {
    /// The endpoint to connect to (tcp/HOST:PORT or tls/HOST:PORT).
    #[arg(long)]
    connect: String,
    /// The host name to claim (the robot's peer: `vision`).
    #[arg(long, default_value = "vision")]
    claim: String,
    /// The authority to trust for a tls/ endpoint.
    #[arg(long)]
    root_ca_certificate: Option<PathBuf>,
    /// A certificate to present (with --private-key).
    #[arg(long, requires = "private_key")]
    certificate: Option<PathBuf>,
    /// Its key.
    #[arg(long, requires = "certificate")]
    private_key: Option<PathBuf>,
    /// Measurements a second.
    #[arg(long, default_value_t = 30.0)]
    rate_hz: f64,
    /// How long to keep at it, s.
    #[arg(long, default_value_t = 10.0)]
    duration_s: f64,
    /// Added to this host's clock in its clock answers and its stamps, ms.
    #[arg(long, default_value_t = 5000, allow_hyphen_values = true)]
    clock_skew_ms: i64,
    /// Hold each clock answer this long first, ms.
    #[arg(long, default_value_t = 0)]
    reply_delay_ms: u64,
    /// Only listen: put nothing, claim nothing, answer no probe.
    #[arg(long)]
    listen_only: bool,
}

#[derive(Serialize)]
struct Report {
    connect: String,
    measurements_put: u64,
    clock_probes_answered: u64,
    messages_heard: u64,
    session_tokens_heard: u64,
}

fn skewed_now(skew_ns: i64) -> u64 {
    monotonic_ns().saturating_add_signed(skew_ns)
}

/// A measurement that, taken by control, turns the robot: step 1's rotation by 90°.
fn forged(sequence: u64, now_ns: u64) -> EpipoleMeasurement {
    let (s, c) = (1.0f64, 0.0f64);
    EpipoleMeasurement {
        header: MessageHeader {
            sequence,
            stamps: StageStamps {
                capture_ns: now_ns,
                camera_out_ns: now_ns,
                vision_in_ns: now_ns,
                vision_out_ns: now_ns,
                ..StageStamps::default()
            },
        },
        method: MeasurementMethod::Fundamental.into(),
        epipoles_defined: WireBool::TRUE,
        e_au_m: 0.5,
        e_du_m: -0.5,
        rotation_defined: WireBool::TRUE,
        rotation: [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        heading_error_rad: std::f64::consts::FRAC_PI_2,
        feature_count: 40,
        inliers: 40,
        ..EpipoleMeasurement::default()
    }
}

fn config(args: &Args) -> Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let mut set = |k: &str, v: String| {
        c.insert_json5(k, &v)
            .map_err(|e| anyhow!("zenoh config {k}: {e}"))
    };
    set("mode", "\"peer\"".into())?;
    set("scouting/multicast/enabled", "false".into())?;
    set("scouting/gossip/enabled", "false".into())?;
    set("connect/endpoints", format!("[{:?}]", args.connect))?;
    set("connect/timeout_ms", "-1".into())?;
    set("connect/exit_on_failure", "false".into())?;
    set("adminspace/enabled", "false".into())?;
    if let Some(ca) = &args.root_ca_certificate {
        set(
            "transport/link/tls/root_ca_certificate",
            format!("{:?}", ca.to_string_lossy()),
        )?;
    }
    if let (Some(cert), Some(key)) = (&args.certificate, &args.private_key) {
        set("transport/link/tls/enable_mtls", "true".into())?;
        set(
            "transport/link/tls/connect_certificate",
            format!("{:?}", cert.to_string_lossy()),
        )?;
        set(
            "transport/link/tls/connect_private_key",
            format!("{:?}", key.to_string_lossy()),
        )?;
    }
    Ok(c)
}

fn main() -> Result<()> {
    let args = Args::parse();
    vs_deployment::init_logging(false);
    anyhow::ensure!(
        args.rate_hz > 0.0
            && args.rate_hz <= 100_000.0
            && args.duration_s > 0.0
            && args.duration_s <= 600.0,
        "--rate-hz in (0, 100000], --duration-s in (0, 600]"
    );
    let session = zenoh::open(config(&args)?)
        .wait()
        .map_err(|e| anyhow!("open the Zenoh session: {e}"))?;
    let skew_ns = args.clock_skew_ms * 1_000_000;
    let answered = Arc::new(AtomicU64::new(0));
    let heard = Arc::new(AtomicU64::new(0));
    let tokens = Arc::new(AtomicU64::new(0));
    let claims = !args.listen_only;
    let _token = claims
        .then(|| {
            session
                .liveliness()
                .declare_token(alive_key(&args.claim))
                .wait()
                .map_err(|e| anyhow!("liveliness token: {e}"))
        })
        .transpose()?;
    let _clock = if !claims {
        None
    } else {
        let answered = answered.clone();
        let delay = Duration::from_millis(args.reply_delay_ms);
        session
            .declare_queryable(clock_key(&args.claim))
            .callback(move |q| {
                std::thread::sleep(delay);
                let now = skewed_now(skew_ns).to_le_bytes();
                if q.reply(q.key_expr().clone(), now.to_vec()).wait().is_ok() {
                    answered.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map(Some)
            .map_err(|e| anyhow!("clock queryable: {e}"))?
    };
    let _listen = {
        let (heard, tokens) = (heard.clone(), tokens.clone());
        let own_key = data_key(CrossingService::EpipoleMeasurements);
        session
            .declare_subscriber(format!("{KEY_ROOT}/data/**"))
            .callback(move |s| {
                // Its own measurements come back to it locally.
                if s.key_expr().as_str() == own_key {
                    return;
                }
                heard.fetch_add(1, Ordering::Relaxed);
                let text = String::from_utf8_lossy(&s.payload().to_bytes()).into_owned();
                if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
                    if v.get("session_token")
                        .and_then(|t| t.as_u64())
                        .is_some_and(|t| t != 0)
                    {
                        tokens.fetch_add(1, Ordering::Relaxed);
                    }
                }
            })
            .wait()
            .map_err(|e| anyhow!("subscribe: {e}"))?
    };
    let publisher = session
        .declare_publisher(data_key(CrossingService::EpipoleMeasurements))
        .congestion_control(zenoh::qos::CongestionControl::Drop)
        .wait()
        .map_err(|e| anyhow!("publisher: {e}"))?;
    let attachment = fingerprint::<EpipoleMeasurement>();
    let period = Duration::from_secs_f64(1.0 / args.rate_hz);
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(args.duration_s);
    let mut put = 0u64;
    let mut next = start;
    while Instant::now() < end {
        if !claims {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        let bytes = encode(&forged(put, skewed_now(skew_ns))).context("encode")?;
        publisher
            .put(bytes)
            .attachment(attachment.as_bytes())
            .wait()
            .map_err(|e| anyhow!("put: {e}"))?;
        put += 1;
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else if now - next > Duration::from_millis(100) {
            next = now; // fell behind: do not burst to catch up
        }
    }
    let report = Report {
        connect: args.connect.clone(),
        measurements_put: put,
        clock_probes_answered: answered.load(Ordering::Relaxed),
        messages_heard: heard.load(Ordering::Relaxed),
        session_tokens_heard: tokens.load(Ordering::Relaxed),
    };
    println!("{}", serde_json::to_string(&report)?);
    let _ = session.close().wait();
    Ok(())
}
