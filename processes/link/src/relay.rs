//! One thread per crossing service. A sender takes each message published on this
//! host and puts it on the service's Zenoh key; a receiver takes each message the peer
//! put there, moves its stamps to this host's clock, publishes it here and wakes the
//! service's subscribers (so control computes at once on a measurement from the other
//! host, as on one host).
//!
//! Neither end ever blocks the pipeline: Zenoh drops under congestion (the newest
//! measurement matters, not a backlog), and a receiver publishes nothing until the
//! peer's clock is known, so no stamp it publishes is in the wrong clock.
//!
//! A receiver's queue is a ring of [`RECEIVE_QUEUE`] samples that drops the oldest,
//! so a peer that floods cannot make this host hold more, nor stall Zenoh's own
//! threads; and of what is queued when the receiver wakes, only the newest sample is
//! published (the others are counted as superseded), so a burst wakes the
//! subscribers (control) once, not once per sample.

use crate::crossing::{data_key, decode, encode, fingerprint, Crossing, Refusal};
use crate::link_state::LinkState;
use anyhow::{anyhow, Context, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use vs_ipc_types::services::process_node;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

/// How long a relay waits for work before it looks at the stop flag.
const POLL: Duration = Duration::from_millis(20);
/// Samples a receiver holds before the oldest is dropped.
pub const RECEIVE_QUEUE: usize = 16;
/// A sender of a service without wake-up events polls this often.
const POLL_WITHOUT_EVENTS: Duration = Duration::from_millis(2);

/// What every relay thread gets.
#[derive(Clone)]
pub struct RelayContext {
    /// The iceoryx2 prefix of this host's deployment.
    pub prefix: String,
    /// The Zenoh session.
    pub session: zenoh::Session,
    /// The shared state and counts.
    pub state: Arc<LinkState>,
    /// Set when the process stops.
    pub stop: Arc<AtomicBool>,
}

/// Sends every message of `T` published on this host to the peer, until stopped.
pub fn send<T: Crossing>(ctx: RelayContext) -> Result<()> {
    let node = process_node(&ctx.prefix).context("join shared memory")?;
    let subscriber = T::open(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("subscribe to {}: {e:?}", T::SERVICE.name()))?;
    let listener = match T::open_events(&node) {
        Some(events) => Some(
            events?
                .listener_builder()
                .create()
                .map_err(|e| anyhow!("listen to {} events: {e:?}", T::SERVICE.name()))?,
        ),
        None => None,
    };
    let publisher = ctx
        .session
        .declare_publisher(data_key(T::SERVICE))
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| anyhow!("declare the Zenoh publisher of {}: {e}", T::SERVICE.name()))?;
    let fingerprint = fingerprint::<T>();
    tracing::info!(service = T::SERVICE.name(), "sending to the peer");
    while !ctx.stop.load(Ordering::SeqCst) {
        match &listener {
            Some(l) => {
                l.timed_wait(|_| {}, POLL)
                    .map_err(|e| anyhow!("wait for {} events: {e:?}", T::SERVICE.name()))?;
            }
            None => std::thread::sleep(POLL_WITHOUT_EVENTS),
        }
        while let Some(sample) = subscriber
            .receive()
            .map_err(|e| anyhow!("receive {}: {e:?}", T::SERVICE.name()))?
        {
            let msg: T = sample.payload().without_secrets();
            drop(sample);
            let bytes = encode(&msg).map_err(|e| anyhow!("encode {}: {e}", T::SERVICE.name()))?;
            publisher
                .put(bytes)
                .attachment(fingerprint.as_bytes())
                .wait()
                .map_err(|e| anyhow!("put {}: {e}", T::SERVICE.name()))?;
            ctx.state.sent.fetch_add(1, Ordering::Relaxed);
        }
    }
    Ok(())
}

/// Publishes on this host every message of `T` the peer sends, until stopped.
pub fn receive<T: Crossing>(ctx: RelayContext) -> Result<()> {
    let node = process_node(&ctx.prefix).context("join shared memory")?;
    let publisher = T::open(&node)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("publish {}: {e:?}", T::SERVICE.name()))?;
    let notifier = match T::open_events(&node) {
        Some(events) => Some(
            events?
                .notifier_builder()
                .create()
                .map_err(|e| anyhow!("notify {} events: {e:?}", T::SERVICE.name()))?,
        ),
        None => None,
    };
    let subscriber = ctx
        .session
        .declare_subscriber(data_key(T::SERVICE))
        .with(zenoh::handlers::RingChannel::new(RECEIVE_QUEUE))
        .wait()
        .map_err(|e| anyhow!("declare the Zenoh subscriber of {}: {e}", T::SERVICE.name()))?;
    tracing::info!(service = T::SERVICE.name(), "receiving from the peer");
    let mut refusals_logged = 0u32;
    while !ctx.stop.load(Ordering::SeqCst) {
        let Some(mut sample) = subscriber
            .recv_timeout(POLL)
            .map_err(|e| anyhow!("Zenoh subscriber of {}: {e}", T::SERVICE.name()))?
        else {
            continue;
        };
        // Only the newest of a burst is published.
        while let Some(newer) = subscriber
            .try_recv()
            .map_err(|e| anyhow!("Zenoh subscriber of {}: {e}", T::SERVICE.name()))?
        {
            sample = newer;
            ctx.state.superseded.fetch_add(1, Ordering::Relaxed);
        }
        let attachment = sample.attachment().map(|a| a.to_bytes());
        let msg: T = match decode(attachment.as_deref(), &sample.payload().to_bytes()) {
            Ok(m) => m,
            Err(refusal) => {
                ctx.state.malformed.fetch_add(1, Ordering::Relaxed);
                if refusals_logged < 5 {
                    refusals_logged += 1;
                    match refusal {
                        Refusal::Fingerprint(theirs) => tracing::error!(service = T::SERVICE.name(), theirs, ours = fingerprint::<T>(), "refused a message of another layout: build both hosts from the same source"),
                        Refusal::Decode(e) => tracing::error!(service = T::SERVICE.name(), error = e, "refused a message that does not decode"),
                    }
                }
                continue;
            }
        };
        let Some(clock) = ctx.state.clock() else {
            ctx.state.unsynced_dropped.fetch_add(1, Ordering::Relaxed);
            continue;
        };
        publisher
            .send_copy(msg.without_secrets().to_local_clock(clock.safe_offset_ns()))
            .map_err(|e| anyhow!("publish {}: {e:?}", T::SERVICE.name()))?;
        if let Some(n) = &notifier {
            n.notify()
                .map_err(|e| anyhow!("notify {}: {e:?}", T::SERVICE.name()))?;
        }
        ctx.state.received.fetch_add(1, Ordering::Relaxed);
    }
    Ok(())
}
