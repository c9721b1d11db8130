//! What every process binary does the same way: logging, and telling its supervisor
//! that it is ready.

use std::io::Write;

/// The line a process prints on stdout once all its ports exist.
pub const READY_LINE: &str = "READY";

/// Initialises `tracing` to stderr, filtered in the usual `RUST_LOG` style (`info` by
/// default), as text or, with `json`, one JSON object per line.
pub fn init_logging(json: bool) {
    // RustDDS logs every locator change and discovery step at `info`: its warnings
    // are what an operator needs, but for the one it gives for every UDP datagram
    // above 1500 bytes (each fragment of an image), and ros2-client's note that
    // `ROS_DISTRO` is unset (nothing here reads it).
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        "info,rustdds=warn,rustdds::network::udp_sender=error,ros2_client=warn,ros2_client::distributions=error".into()
    });
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    // A second initialisation (tests that call this twice) is harmless.
    let _ = if json {
        builder.json().try_init()
    } else {
        builder.try_init()
    };
}

/// Tells the supervisor this process is ready: prints [`READY_LINE`] on stdout.
pub fn announce_ready() {
    let mut out = std::io::stdout().lock();
    // A closed stdout (no supervisor) is not an error.
    let _ = writeln!(out, "{READY_LINE}");
    let _ = out.flush();
}
