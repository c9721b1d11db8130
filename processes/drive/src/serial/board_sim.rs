//! A simulated motor-controller board on the master end of a pseudo-terminal: what
//! the tests (and a dry run of a hardware deployment) put behind the serial backend.
//! It speaks the protocol of [`super::frame`], integrates its wheels, answers every
//! wheel command with a status, and records every setpoint it receives. Faults are
//! injected by the test: status flags (emergency stop, motor fault, over-current),
//! silence, corrupted frames, a restart, or a port it never reads.

use super::frame::{Frame, Parser, StatusFlags};
use super::kinematics::DiffDrive;
use std::fs::File;
use std::io::{self, Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, RawFd};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU16, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use vs_geometry::Pose2;

/// A pseudo-terminal: the board's master end, and the slave's path for the drive.
pub struct Pty {
    /// The board's end.
    pub master: File,
    /// The path the drive opens (`/dev/pts/N`).
    pub slave_path: PathBuf,
    /// The slave kept open, so the pty survives the drive closing and reopening it.
    pub slave: File,
}

impl Pty {
    /// Opens a new pseudo-terminal pair.
    pub fn open() -> io::Result<Self> {
        let (mut master, mut slave): (RawFd, RawFd) = (-1, -1);
        // SAFETY: openpty writes two descriptors; the name, termios and winsize are
        // optional and passed as null.
        let rc = unsafe {
            libc::openpty(
                &mut master,
                &mut slave,
                std::ptr::null_mut(),
                std::ptr::null(),
                std::ptr::null(),
            )
        };
        if rc != 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: both descriptors were just opened and are owned here alone.
        let (master, slave) = unsafe { (File::from_raw_fd(master), File::from_raw_fd(slave)) };
        let slave_path = std::fs::read_link(format!("/proc/self/fd/{}", slave.as_raw_fd()))?;
        Ok(Self {
            master,
            slave_path,
            slave,
        })
    }
}

/// How the simulated board misbehaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum BoardMode {
    /// Answers every command.
    Normal = 0,
    /// Corrupts, repeats and invents some status frames.
    CorruptSome = 1,
    /// Applies commands but answers none.
    Silent = 2,
    /// Reads nothing: the port fills and never drains.
    Deaf = 3,
}

/// One wheel command as the board received it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    /// When it arrived.
    pub at: Instant,
    /// Left wheel, mrad/s.
    pub left_mrad_s: i32,
    /// Right wheel, mrad/s.
    pub right_mrad_s: i32,
    /// The status flags the board reported at that moment.
    pub flags: u16,
}

struct Shared {
    mode: AtomicU8,
    flags: AtomicU16,
    restart: AtomicBool,
    stop: AtomicBool,
    truth: Mutex<Pose2>,
    received: Mutex<Vec<Received>>,
}

/// The running board (a thread); dropping it stops the thread.
pub struct SimBoard {
    shared: Arc<Shared>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl SimBoard {
    /// Starts the board on `master` with the base's geometry.
    pub fn start(master: File, base: DiffDrive) -> Self {
        let shared = Arc::new(Shared {
            mode: AtomicU8::new(BoardMode::Normal as u8),
            flags: AtomicU16::new(0),
            restart: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            truth: Mutex::new(Pose2::new(0.0, 0.0, 0.0)),
            received: Mutex::new(Vec::new()),
        });
        let s = shared.clone();
        let thread = std::thread::spawn(move || run(master, base, &s));
        Self {
            shared,
            thread: Some(thread),
        }
    }

    /// Sets how the board misbehaves.
    pub fn set_mode(&self, mode: BoardMode) {
        self.shared.mode.store(mode as u8, Ordering::SeqCst);
    }

    /// Sets the status flags it reports ([`StatusFlags`]' constants).
    pub fn set_flags(&self, flags: u16) {
        self.shared.flags.store(flags, Ordering::SeqCst);
    }

    /// Restarts the board: its status sequence and encoder counts start from zero.
    pub fn restart(&self) {
        self.shared.restart.store(true, Ordering::SeqCst);
    }

    /// The board's true pose (what odometry should reproduce).
    pub fn truth(&self) -> Pose2 {
        match self.shared.truth.lock() {
            Ok(p) => *p,
            Err(poisoned) => *poisoned.into_inner(),
        }
    }

    /// Every wheel command received so far.
    pub fn received(&self) -> Vec<Received> {
        self.shared
            .received
            .lock()
            .map(|r| r.clone())
            .unwrap_or_default()
    }

    /// The last wheel command received.
    pub fn last_setpoint(&self) -> Option<(i32, i32)> {
        self.shared
            .received
            .lock()
            .ok()
            .and_then(|r| r.last().map(|c| (c.left_mrad_s, c.right_mrad_s)))
    }
}

impl Drop for SimBoard {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(mut master: File, base: DiffDrive, s: &Shared) {
    // SAFETY: a valid descriptor owned by `master`; non-blocking reads below.
    unsafe {
        let fd = master.as_raw_fd();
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
    let per_m = base.ticks_per_revolution / (2.0 * std::f64::consts::PI * base.wheel_radius_m);
    while !s.stop.load(Ordering::Relaxed) {
        let mode = s.mode.load(Ordering::Relaxed);
        if mode == BoardMode::Deaf as u8 {
            std::thread::sleep(Duration::from_millis(1));
            continue;
        }
        match master.read(&mut buf) {
            Ok(n) if n > 0 => parser.push(&buf[..n]),
            _ => std::thread::sleep(Duration::from_micros(200)),
        }
        if s.restart.swap(false, Ordering::SeqCst) {
            seq = 0;
            ticks = (0.0, 0.0);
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
            let flags = s.flags.load(Ordering::SeqCst);
            let dt = last.elapsed().as_secs_f64();
            last = Instant::now();
            let (dl, dr) = (
                wheels.0 * dt * base.wheel_radius_m,
                wheels.1 * dt * base.wheel_radius_m,
            );
            if let Ok(mut pose) = s.truth.lock() {
                *pose = base.integrate(&pose, dl, dr);
            }
            ticks = (ticks.0 + dl * per_m, ticks.1 + dr * per_m);
            // A board with a fault flag set keeps its motors off, whatever it is sent.
            let stops = StatusFlags(flags).any_fault();
            wheels = if stops {
                (0.0, 0.0)
            } else {
                (
                    f64::from(left_mrad_s) * 1e-3,
                    f64::from(right_mrad_s) * 1e-3,
                )
            };
            if let Ok(mut r) = s.received.lock() {
                r.push(Received {
                    at: last,
                    left_mrad_s,
                    right_mrad_s,
                    flags,
                });
            }
            if mode == BoardMode::Silent as u8 {
                continue;
            }
            let status = Frame::Status {
                sequence: seq,
                ack_sequence: sequence,
                left_ticks: ticks.0.round() as i32,
                right_ticks: ticks.1.round() as i32,
                flags: StatusFlags(flags),
            };
            seq = seq.wrapping_add(1);
            replies += 1;
            let mut bytes = status.encode();
            if mode == BoardMode::CorruptSome as u8 {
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
}
