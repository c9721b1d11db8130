//! The serial backend against a simulated motor-controller board on the other end of
//! a pseudo-terminal: round trips at 1 kHz, odometry, rejected frames, silence and
//! reconnection.

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{FromRawFd, RawFd};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use vs_control::{LimitsConfig, Twist};
use vs_drive::serial::frame::{Frame, Parser, StatusFlags};
use vs_drive::serial::kinematics::DiffDrive;
use vs_drive::serial::link::LinkConfig;
use vs_drive::serial::{SerialBase, SerialConfig};
use vs_geometry::Pose2;
use vs_ipc_types::DriveFault;

const BASE: DiffDrive = DiffDrive {
    wheel_radius_m: 0.05,
    track_width_m: 0.3,
    ticks_per_revolution: 4096.0,
};

/// What the simulated board does wrong.
const NORMAL: u8 = 0;
const CORRUPT_SOME: u8 = 1;
const SILENT: u8 = 2;

/// A pty pair: the board's master end and the slave's path.
fn pty() -> (File, PathBuf, File) {
    let (mut master, mut slave): (RawFd, RawFd) = (-1, -1);
    // SAFETY: openpty writes two descriptors; the name, termios and winsize are optional.
    let rc = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(rc, 0, "openpty");
    let path = std::fs::read_link(format!("/proc/self/fd/{slave}")).unwrap();
    // SAFETY: both descriptors were just opened and are owned here.
    unsafe { (File::from_raw_fd(master), path, File::from_raw_fd(slave)) }
}

/// The board: applies wheel commands, integrates its wheels, answers each command
/// with a status. Its true pose is what odometry should reproduce.
struct Board {
    mode: Arc<AtomicU8>,
    stop: Arc<AtomicBool>,
    truth: Arc<Mutex<Pose2>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Board {
    fn start(mut master: File) -> Self {
        let mode = Arc::new(AtomicU8::new(NORMAL));
        let stop = Arc::new(AtomicBool::new(false));
        let truth = Arc::new(Mutex::new(Pose2::new(0.0, 0.0, 0.0)));
        let (m, s, t) = (mode.clone(), stop.clone(), truth.clone());
        let thread = std::thread::spawn(move || {
            // SAFETY: a valid descriptor; non-blocking reads with poll below.
            unsafe {
                let fd = std::os::fd::AsRawFd::as_raw_fd(&master);
                libc::fcntl(
                    fd,
                    libc::F_SETFL,
                    libc::fcntl(fd, libc::F_GETFL) | libc::O_NONBLOCK,
                );
            }
            let mut parser = Parser::new();
            let (mut wheels, mut ticks) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
            let mut last = Instant::now();
            let mut seq = 0u8;
            let mut replies = 0u32;
            let mut buf = [0u8; 4096];
            while !s.load(Ordering::Relaxed) {
                match master.read(&mut buf) {
                    Ok(n) if n > 0 => parser.push(&buf[..n]),
                    _ => std::thread::sleep(Duration::from_micros(200)),
                }
                while let Some(f) = parser.next_frame() {
                    let Ok(Frame::WheelCommand {
                        sequence,
                        left_mrad_s,
                        right_mrad_s,
                    }) = f
                    else {
                        continue;
                    };
                    let dt = last.elapsed().as_secs_f64();
                    last = Instant::now();
                    let (dl, dr) = (
                        wheels.0 * dt * BASE.wheel_radius_m,
                        wheels.1 * dt * BASE.wheel_radius_m,
                    );
                    {
                        let mut pose = t.lock().unwrap();
                        *pose = BASE.integrate(&pose, dl, dr);
                    }
                    let per_m = BASE.ticks_per_revolution
                        / (2.0 * std::f64::consts::PI * BASE.wheel_radius_m);
                    ticks = (ticks.0 + dl * per_m, ticks.1 + dr * per_m);
                    wheels = (
                        f64::from(left_mrad_s) * 1e-3,
                        f64::from(right_mrad_s) * 1e-3,
                    );
                    let mode = m.load(Ordering::Relaxed);
                    if mode == SILENT {
                        continue;
                    }
                    let status = Frame::Status {
                        sequence: seq,
                        ack_sequence: sequence,
                        left_ticks: ticks.0.round() as i32,
                        right_ticks: ticks.1.round() as i32,
                        flags: StatusFlags(0),
                    };
                    seq = seq.wrapping_add(1);
                    replies += 1;
                    let mut bytes = status.encode();
                    if mode == CORRUPT_SOME {
                        if replies.is_multiple_of(10) {
                            bytes[8] ^= 0x10; // a flipped bit in the ticks: the CRC catches it
                        } else if replies.is_multiple_of(15) {
                            let again = status.encode(); // a repeated frame: out of sequence
                            bytes.extend_from_slice(&again);
                        } else if replies.is_multiple_of(17) {
                            // A frame acknowledging a command never sent, with wild ticks.
                            bytes.extend_from_slice(
                                &Frame::Status {
                                    sequence: seq,
                                    ack_sequence: sequence.wrapping_add(100),
                                    left_ticks: 1 << 30,
                                    right_ticks: -(1 << 30),
                                    flags: StatusFlags(0),
                                }
                                .encode(),
                            );
                            seq = seq.wrapping_add(1);
                        }
                    }
                    let _ = master.write_all(&bytes);
                }
            }
        });
        Self {
            mode,
            stop,
            truth,
            thread: Some(thread),
        }
    }
}

impl Drop for Board {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn serial_base(path: PathBuf) -> SerialBase {
    let cfg = SerialConfig {
        link: LinkConfig {
            path,
            baud: 115_200,
            status_timeout_ms: 50,
            reconnect_interval_ms: 100,
        },
        base: BASE,
    };
    let limits = LimitsConfig {
        dead_zone_v_m_s: 0.0,
        dead_zone_omega_rad_s: 0.0,
        ..LimitsConfig::default()
    };
    SerialBase::new(cfg, limits, Pose2::new(0.0, 0.0, 0.0), 100_000_000)
}

/// Runs the host at 1 kHz for `steps` with a fresh command each step.
fn drive(host: &mut SerialBase, steps: u32, cmd: Twist) {
    let start = Instant::now();
    let period = Duration::from_millis(1);
    for k in 0..steps {
        let now_ns = start.elapsed().as_nanos() as u64;
        host.on_command(cmd, now_ns);
        host.step(1e-3, now_ns);
        let next = start + period * (k + 1);
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
}

#[test]
fn commands_round_trip_at_1_khz_and_odometry_follows_the_board() {
    let (master, path, _slave) = pty();
    let board = Board::start(master);
    let mut host = serial_base(path);
    drive(&mut host, 2000, Twist::new(0.3, 0.5));
    let c = host.counters();
    eprintln!("{c:?}");
    assert!(c.commands_sent >= 1990, "{c:?}");
    assert!(
        c.statuses_accepted as f64 >= 0.95 * c.commands_sent as f64,
        "{c:?}"
    );
    assert_eq!(
        (c.crc_errors, c.malformed, c.out_of_sequence, c.timeouts),
        (0, 0, 0, 0),
        "{c:?}"
    );
    assert_eq!(host.fault(), DriveFault::None);
    let truth = *board.truth.lock().unwrap();
    let odo = host.odometry();
    eprintln!("board {truth:?}, odometry {odo:?}");
    assert!(truth.x_m > 0.3, "the board moved: {truth:?}");
    // The board integrated one more command interval than it reported.
    assert!(
        (truth.x_m - odo.x_m).hypot(truth.y_m - odo.y_m) < 2e-3
            && (truth.theta_rad - odo.theta_rad).abs() < 5e-3,
        "board {truth:?} odometry {odo:?}"
    );
}

#[test]
fn corrupted_and_out_of_sequence_frames_are_rejected_counted_and_never_acted_on() {
    let (master, path, _slave) = pty();
    let board = Board::start(master);
    board.mode.store(CORRUPT_SOME, Ordering::Relaxed);
    let mut host = serial_base(path);
    drive(&mut host, 1500, Twist::new(0.2, -0.3));
    let c = host.counters();
    eprintln!("{c:?}");
    assert!(c.crc_errors >= 100, "{c:?}");
    assert!(c.out_of_sequence >= 100, "{c:?}");
    let truth = *board.truth.lock().unwrap();
    let odo = host.odometry();
    assert!(
        (truth.x_m - odo.x_m).hypot(truth.y_m - odo.y_m) < 2e-3,
        "a rejected frame moved odometry: board {truth:?} odometry {odo:?}"
    );
}

#[test]
fn a_silent_board_stops_the_robot_and_the_link_reconnects() {
    let (master, path, _slave) = pty();
    let board = Board::start(master);
    let mut host = serial_base(path);
    drive(&mut host, 300, Twist::new(0.3, 0.0));
    assert_eq!(host.fault(), DriveFault::None);
    board.mode.store(SILENT, Ordering::Relaxed);
    drive(&mut host, 400, Twist::new(0.3, 0.0));
    assert_eq!(
        host.fault(),
        DriveFault::MotorFault,
        "no status within 50 ms: stopped"
    );
    assert_eq!(host.applied(), Twist::ZERO);
    board.mode.store(NORMAL, Ordering::Relaxed);
    drive(&mut host, 400, Twist::new(0.3, 0.0));
    let c = host.counters();
    eprintln!("{c:?}");
    assert!(c.timeouts >= 1 && c.reconnects >= 1, "{c:?}");
    assert_eq!(host.fault(), DriveFault::None, "reports again: running");
    assert!(host.applied().v_m_s > 0.0);
}
