//! The peer: its presence (Zenoh liveliness tokens) and its clock (a query the peer's
//! link answers with its `CLOCK_MONOTONIC`).

use crate::clock_estimate::ClockSample;
use crate::crossing::{alive_key, clock_key};
use crate::relay::RelayContext;
use anyhow::{anyhow, Result};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use vs_ipc_types::monotonic_ns;
use zenoh::query::ConsolidationMode;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// What must live as long as the link: this host's token and clock answerer, and the
/// watch on the peer's token.
pub struct PeerWatch {
    _token: zenoh::liveliness::LivelinessToken,
    _clock: zenoh::query::Queryable<()>,
    _watch: zenoh::pubsub::Subscriber<()>,
}

/// Declares this host present, answers its clock probes, and follows the peer's
/// presence into `ctx.state` (counting its losses and returns).
pub fn watch(ctx: &RelayContext, host: &str, peer: &str) -> Result<PeerWatch> {
    let session = &ctx.session;
    let token = session
        .liveliness()
        .declare_token(alive_key(host))
        .wait()
        .map_err(|e| anyhow!("declare the liveliness token: {e}"))?;
    let clock = session
        .declare_queryable(clock_key(host))
        .callback(|query| {
            let now = monotonic_ns().to_le_bytes();
            if let Err(e) = query.reply(query.key_expr().clone(), now.to_vec()).wait() {
                tracing::warn!(error = %e, "answer a clock probe");
            }
        })
        .wait()
        .map_err(|e| anyhow!("declare the clock queryable: {e}"))?;
    let state = ctx.state.clone();
    let peer_name = peer.to_string();
    let watch = session
        .liveliness()
        .declare_subscriber(alive_key(peer))
        .history(true)
        .callback(move |sample| match sample.kind() {
            SampleKind::Put => {
                tracing::info!(peer = %peer_name, "peer connected");
                state.on_peer_up();
            }
            SampleKind::Delete => {
                tracing::warn!(peer = %peer_name, "peer lost: nothing crosses until it is back");
                state.on_peer_down();
            }
        })
        .wait()
        .map_err(|e| anyhow!("watch the peer's liveliness: {e}"))?;
    Ok(PeerWatch {
        _token: token,
        _clock: clock,
        _watch: watch,
    })
}

/// Probes the peer's clock every `period` while it is there, until stopped. Each
/// probe takes the first answer only (no consolidation, which would keep the last),
/// and waits for it `max_rtt` at most: a later answer would be discarded anyway.
pub fn probe_clock(
    ctx: RelayContext,
    peer: &str,
    period: Duration,
    max_rtt: Duration,
) -> Result<()> {
    let key = clock_key(peer);
    let mut logged_sync = false;
    let mut logged_slow = 0u32;
    while !ctx.stop.load(Ordering::SeqCst) {
        let next = Instant::now() + period;
        if ctx.state.connected() {
            let t0 = monotonic_ns();
            let replies = ctx
                .session
                .get(&key)
                .consolidation(ConsolidationMode::None)
                .timeout(max_rtt.min(period))
                .wait()
                .map_err(|e| anyhow!("probe the peer's clock: {e}"))?;
            let mut answered = false;
            while let Ok(reply) = replies.recv() {
                let t1 = monotonic_ns();
                let Ok(sample) = reply.result() else { continue };
                let bytes = sample.payload().to_bytes();
                let Ok(raw) = <[u8; 8]>::try_from(bytes.as_ref()) else {
                    tracing::warn!(len = bytes.len(), "a clock answer of the wrong size");
                    continue;
                };
                let Some(s) = ClockSample::from_probe(t0, u64::from_le_bytes(raw), t1) else {
                    continue;
                };
                answered = true;
                if !ctx.state.add_clock_sample(s) {
                    if logged_slow < 5 {
                        logged_slow += 1;
                        tracing::warn!(
                            rtt_ms = s.rtt_ns as f64 / 1e6,
                            max_rtt_ms = max_rtt.as_secs_f64() * 1e3,
                            "a clock probe slower than link.clock_max_rtt_ms: discarded"
                        );
                    }
                } else if !logged_sync {
                    logged_sync = true;
                    tracing::info!(
                        offset_ns = s.offset_ns,
                        rtt_ns = s.rtt_ns,
                        "peer clock estimated"
                    );
                }
                break;
            }
            if !answered {
                ctx.state.add_unanswered_probe();
            }
        } else {
            logged_sync = false;
        }
        let rest = next.saturating_duration_since(Instant::now());
        std::thread::sleep(rest.min(period));
    }
    Ok(())
}
