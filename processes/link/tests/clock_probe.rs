//! The link's clock probe against a real Zenoh peer that answers late (issue 29): two
//! sessions from `session_config::zenoh_config` on loopback, the robot's probing the
//! PC's clock with `peer::probe_clock`. The PC answers with its clock 3 s ahead,
//! after holding each query for a set delay. Under `clock_max_rtt_ms` (40 ms) the
//! estimate is kept with its error bound, and a message stamped on the PC and moved
//! by the safe offset is never judged younger than it is and at most older by the
//! round trip: control's 0.2 s staleness limit, in true time, stays at or under
//! 0.2 s (and over 0.2 s less the bound). Over the bound every probe is discarded (and
//! counted) and nothing is estimated, so nothing received would be published. Loopback only; every
//! wait is bounded.
//!
//! `cargo test --release -p vs-link --test clock_probe` runs it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use vs_deployment::{CrossingService, LinkConfig};
use vs_ipc_types::monotonic_ns;
use vs_link::crossing::clock_key;
use vs_link::link_state::LinkState;
use vs_link::relay::RelayContext;
use vs_link::{peer, session_config};
use vs_test_support::free_port;
use zenoh::Wait;

const AHEAD_NS: u64 = 3_000_000_000;
const MAX_RTT_MS: u64 = 40;

fn link(listen: Vec<String>, connect: Vec<String>) -> LinkConfig {
    let robot = !listen.is_empty();
    LinkConfig {
        host: if robot { "robot" } else { "vision" }.into(),
        peer: if robot { "vision" } else { "robot" }.into(),
        listen,
        connect,
        send: vec![CrossingService::DriveState],
        receive: vec![CrossingService::EpipoleMeasurements],
        lease_ms: 1000,
        clock_probe_ms: 50,
        clock_max_rtt_ms: MAX_RTT_MS,
        tls: None,
        insecure_plaintext_any_host_can_steer: false,
    }
}

/// Probes, for `for_how_long`, a PC that holds each answer `delay`; the robot's
/// state afterwards.
fn probe_a_pc_that_answers_after(delay: Duration, for_how_long: Duration) -> Arc<LinkState> {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let robot =
        zenoh::open(session_config::zenoh_config(&link(vec![endpoint.clone()], vec![])).unwrap())
            .wait()
            .unwrap();
    let pc = zenoh::open(session_config::zenoh_config(&link(vec![], vec![endpoint])).unwrap())
        .wait()
        .unwrap();
    let _answers = pc
        .declare_queryable(clock_key("vision"))
        .callback(move |q| {
            std::thread::sleep(delay);
            let now = (monotonic_ns() + AHEAD_NS).to_le_bytes();
            let _ = q.reply(q.key_expr().clone(), now.to_vec()).wait();
        })
        .wait()
        .unwrap();
    let ctx = RelayContext {
        prefix: String::new(),
        session: robot.clone(),
        state: Arc::new(LinkState::new(MAX_RTT_MS * 1_000_000)),
        stop: Arc::new(AtomicBool::new(false)),
    };
    ctx.state.on_peer_up();
    let state = ctx.state.clone();
    let stop = ctx.stop.clone();
    let prober = std::thread::spawn(move || {
        peer::probe_clock(
            ctx,
            "vision",
            Duration::from_millis(50),
            Duration::from_millis(MAX_RTT_MS),
        )
    });
    let until = Instant::now() + for_how_long;
    while Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
    }
    stop.store(true, Ordering::SeqCst);
    prober.join().unwrap().unwrap();
    pc.close().wait().unwrap();
    robot.close().wait().unwrap();
    state
}

#[test]
fn a_late_answer_never_makes_a_message_look_younger_and_one_over_the_bound_is_discarded() {
    for delay_ms in [0u64, 10, 30] {
        let state = probe_a_pc_that_answers_after(
            Duration::from_millis(delay_ms),
            Duration::from_millis(1500),
        );
        let now = monotonic_ns();
        let clock = state
            .clock_at(now)
            .unwrap_or_else(|| panic!("held {delay_ms} ms: no estimate"));
        // A measurement made on the PC 150 ms ago (true time), stamped in its clock.
        let made = now - 150_000_000;
        let stamp = made + AHEAD_NS;
        let judged_made = stamp as i64 - clock.safe_offset_ns();
        let judged_age_ns = now as i64 - judged_made;
        let older_by_ns = judged_age_ns - 150_000_000;
        // Control holds once the judged age passes 0.2 s: in true time, at
        // 0.2 s - older_by.
        let effective_limit_s = 0.2 - older_by_ns as f64 / 1e9;
        eprintln!(
            "held {delay_ms} ms: offset {} ns (true {AHEAD_NS}), bound {} ns, rtt {} ns; judged older by {:.2} ms; effective staleness limit {:.4} s",
            clock.offset_ns,
            clock.error_ns,
            clock.rtt_ns,
            older_by_ns as f64 / 1e6,
            effective_limit_s
        );
        assert!(older_by_ns >= 0, "held {delay_ms} ms: judged younger");
        assert!(
            older_by_ns as u64 <= 2 * clock.error_ns + 1,
            "held {delay_ms} ms: older by more than twice the bound"
        );
        assert!(effective_limit_s <= 0.2);
        assert!(effective_limit_s >= 0.2 - MAX_RTT_MS as f64 / 1e3 - 0.001);
    }
    // Held over the bound: every answer is discarded, nothing is estimated.
    let state =
        probe_a_pc_that_answers_after(Duration::from_millis(60), Duration::from_millis(1500));
    let status = state.status(monotonic_ns());
    eprintln!(
        "held 60 ms: synced {}, probes discarded {}",
        status.clock_synced.is_true(),
        status.clock_probes_discarded
    );
    assert!(
        !status.clock_synced.is_true(),
        "an answer over the bound was kept"
    );
}
