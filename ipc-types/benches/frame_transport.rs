//! Frame transport: publish-to-receive latency of an `ImageFrame` (a 2.8 MB sample
//! carrying a 640x480 RGB image, 921,600 bytes) over the
//! pipeline's own iceoryx2 path (zero-copy publish-subscribe plus an event that wakes
//! the receiver's WaitSet), between two processes, beside
//! (a) a 64-byte message over the same path and
//! (b) a Unix-domain socket that copies the same 921,600 bytes.
//!
//! `cargo bench -p vs-ipc-types --bench frame_transport [-- FRAMES]` (default 10,000
//! per transport). The latency runs from just before `send` to the receiver holding
//! the sample (or, for the socket, the last byte), on `CLOCK_MONOTONIC`. Frames are
//! paced at 1 kHz so that each measures one wake-up, not a queue.

use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Command, Stdio};
use std::time::Duration;
use vs_ipc_types::event_loop::{run_until_signal, LoopEnd};
use vs_ipc_types::services::{config_with_prefix, open_frame_events, open_image_frames};
use vs_ipc_types::{monotonic_ns, ImageFrame, MessageHeader, DEFAULT_HEIGHT_PX, DEFAULT_WIDTH_PX};

/// Bytes of the 640x480 RGB image a frame carries here; the socket copies as many.
const FRAME_BYTES: usize = (DEFAULT_WIDTH_PX * DEFAULT_HEIGHT_PX * 3) as usize;

/// A 64-byte message: the common header and one word.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("vs::bench::Small")]
#[repr(C)]
struct Small {
    header: MessageHeader,
    word: u64,
}

const SMALL_EVENTS: &str = "vs/bench/small/ready";
const SMALL: &str = "vs/bench/small";

fn small_service(
    node: &Node<ipc::Service>,
) -> iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, Small, ()> {
    // The same quality of service as the frame channel.
    node.service_builder(&ServiceName::new(SMALL).unwrap())
        .publish_subscribe::<Small>()
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(2)
        .history_size(0)
        .max_publishers(1)
        .max_subscribers(2)
        .subscriber_max_borrowed_samples(1)
        .open_or_create()
        .unwrap()
}

fn small_events(
    node: &Node<ipc::Service>,
) -> iceoryx2::service::port_factory::event::PortFactory<ipc::Service> {
    node.service_builder(&ServiceName::new(SMALL_EVENTS).unwrap())
        .event()
        .max_notifiers(2)
        .max_listeners(4)
        .open_or_create()
        .unwrap()
}

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 10_000_000_000, 3).unwrap()
}

/// Prints `p50 p99 max` in nanoseconds on stdout.
fn report(h: &Histogram<u64>) {
    println!(
        "{} {} {}",
        h.value_at_quantile(0.5),
        h.value_at_quantile(0.99),
        h.max()
    );
}

/// Waits in a WaitSet on `listener` and records, for `n` samples of `sub`, the time
/// from the stamp `sent_ns` reads to their receipt.
fn receive_all<T: std::fmt::Debug + ZeroCopySend>(
    sub: &iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    listener: &iceoryx2::port::listener::Listener<ipc::Service>,
    n: u64,
    sent_ns: impl Fn(&T) -> u64,
    h: &mut Histogram<u64>,
) {
    let waitset = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
    let guard = waitset.attach_notification(listener).unwrap();
    println!("ready");
    let mut got = 0;
    let end = run_until_signal(&waitset, |id| {
        if id.has_event_from(&guard) {
            let _ = listener.try_wait(|_| {});
            while let Some(s) = sub.receive().unwrap() {
                h.record(monotonic_ns() - sent_ns(&s)).unwrap();
                got += 1;
            }
        }
        if got >= n {
            CallbackProgression::Stop
        } else {
            CallbackProgression::Continue
        }
    });
    assert_eq!(end.unwrap(), LoopEnd::Stopped);
}

/// The receiving process: `ROLE=frames|small|socket PREFIX N`.
fn receiver(role: &str, prefix: &str, n: u64) {
    let mut h = histogram();
    if role == "socket" {
        let mut stream = UnixStream::connect(prefix).unwrap();
        let mut buf = vec![0u8; FRAME_BYTES];
        for _ in 0..n {
            stream.read_exact(&mut buf).unwrap();
            let sent = u64::from_le_bytes(buf[..8].try_into().unwrap());
            h.record(monotonic_ns() - sent).unwrap();
        }
        report(&h);
        return;
    }
    let node = NodeBuilder::new()
        .config(&config_with_prefix(prefix).unwrap())
        .create::<ipc::Service>()
        .unwrap();
    if role == "frames" {
        let sub = open_image_frames(&node)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        let listener = open_frame_events(&node)
            .unwrap()
            .listener_builder()
            .create()
            .unwrap();
        receive_all(
            &sub,
            &listener,
            n,
            |f: &ImageFrame| f.header.stamps.capture_ns,
            &mut h,
        );
    } else {
        let sub = small_service(&node).subscriber_builder().create().unwrap();
        let listener = small_events(&node).listener_builder().create().unwrap();
        receive_all(
            &sub,
            &listener,
            n,
            |m: &Small| m.header.stamps.capture_ns,
            &mut h,
        );
    }
    report(&h);
}

fn spawn_receiver(role: &str, prefix: &str, n: u64) -> std::process::Child {
    Command::new(std::env::current_exe().unwrap())
        .env("FRAME_TRANSPORT_ROLE", role)
        .args([prefix, &n.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap()
}

fn read_line(child: &mut std::process::Child) -> String {
    let out = child.stdout.as_mut().unwrap();
    let mut line = Vec::new();
    let mut byte = [0u8];
    while out.read(&mut byte).unwrap() == 1 && byte[0] != b'\n' {
        line.push(byte[0]);
    }
    String::from_utf8(line).unwrap()
}

fn figures(child: &mut std::process::Child) -> [f64; 3] {
    let line = read_line(child);
    child.wait().unwrap();
    let v: Vec<f64> = line
        .split_whitespace()
        .map(|x| x.parse::<f64>().unwrap() / 1000.0)
        .collect();
    [v[0], v[1], v[2]]
}

fn pace() {
    std::thread::sleep(Duration::from_micros(1000));
}

fn main() {
    if let Ok(role) = std::env::var("FRAME_TRANSPORT_ROLE") {
        let args: Vec<String> = std::env::args().skip(1).collect();
        receiver(&role, &args[0], args[1].parse().unwrap());
        return;
    }
    let n: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(10_000);
    let prefix = format!("vs_bench_transport_{}_", std::process::id());
    let config = config_with_prefix(&prefix).unwrap();
    let node = NodeBuilder::new()
        .config(&config)
        .create::<ipc::Service>()
        .unwrap();

    // 640x480 frames over the pipeline's frame channel.
    let frames = open_image_frames(&node)
        .unwrap()
        .publisher_builder()
        .max_loaned_samples(1)
        .create()
        .unwrap();
    let frame_events = open_frame_events(&node)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let mut rx = spawn_receiver("frames", &prefix, n);
    assert_eq!(read_line(&mut rx), "ready");
    std::thread::sleep(Duration::from_millis(100));
    for k in 0..n {
        let mut slot = frames.loan_uninit().unwrap();
        let frame = ImageFrame::init_in_place(slot.payload_mut());
        frame.header.sequence = k;
        frame.pixels[(k as usize * 4099) % FRAME_BYTES] = k as u8;
        frame.header.stamps.capture_ns = monotonic_ns();
        // SAFETY: init_in_place initialised the whole payload.
        unsafe { slot.assume_init() }.send().unwrap();
        frame_events.notify().unwrap();
        pace();
    }
    let big = figures(&mut rx);

    // 64-byte messages over the same kind of path.
    let small = small_service(&node).publisher_builder().create().unwrap();
    let small_ev = small_events(&node).notifier_builder().create().unwrap();
    let mut rx = spawn_receiver("small", &prefix, n);
    assert_eq!(read_line(&mut rx), "ready");
    std::thread::sleep(Duration::from_millis(100));
    for k in 0..n {
        let mut msg = Small {
            header: MessageHeader::new(k),
            word: k,
        };
        msg.header.stamps.capture_ns = monotonic_ns();
        small.send_copy(msg).unwrap();
        small_ev.notify().unwrap();
        pace();
    }
    let tiny = figures(&mut rx);

    // The same frame copied through a Unix-domain socket.
    let path = std::env::temp_dir().join(format!("{prefix}.sock"));
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path).unwrap();
    let mut rx = spawn_receiver("socket", &path.to_string_lossy(), n);
    let (mut stream, _) = listener.accept().unwrap();
    let mut buf = vec![7u8; FRAME_BYTES];
    for _ in 0..n {
        buf[..8].copy_from_slice(&monotonic_ns().to_le_bytes());
        stream.write_all(&buf).unwrap();
        pace();
    }
    let socket = figures(&mut rx);
    let _ = std::fs::remove_file(&path);

    drop((frames, frame_events, small, small_ev, node));
    // SAFETY: every node of this prefix is gone.
    let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) };

    println!("frame transport, {n} messages each, publish to receive (us):");
    println!("| transport | p50 | p99 | max |");
    println!("|---|---|---|---|");
    for (name, f) in [
        ("iceoryx2, 640x480 frame (2.8 MB sample)", big),
        ("iceoryx2, 64-byte message", tiny),
        ("Unix socket, 921,600-byte copy", socket),
    ] {
        println!("| {name} | {:.1} | {:.1} | {:.1} |", f[0], f[1], f[2]);
    }
    println!(
        "frame / 64-byte p50 ratio: {:.2} (target <= 1.5)",
        big[0] / tiny[0]
    );
    println!(
        "socket / frame p50 ratio: {:.1} (target >= 20)",
        socket[0] / big[0]
    );
    println!("frame p99: {:.1} us (target <= 50)", big[1]);
}
