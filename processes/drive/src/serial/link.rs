//! The host end of the serial link: sequence numbers, validation of what comes back,
//! timeouts and reconnection. Nothing that fails a check is acted on; everything is
//! counted.

use super::frame::{Frame, FrameError, Parser, StatusFlags};
use super::port::SerialPort;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How to reach the board.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialLinkConfig {
    /// The serial device, for example `/dev/ttyACM0`.
    pub path: PathBuf,
    /// Baud rate.
    pub baud: u32,
    /// No valid status for this long: the link is down (the robot is stopped), ms.
    pub status_timeout_ms: u64,
    /// While down, reopen the port this often, ms.
    pub reconnect_interval_ms: u64,
}

/// What the link has seen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct LinkCounters {
    /// Wheel commands written.
    pub commands_sent: u64,
    /// Status frames that passed every check.
    pub statuses_accepted: u64,
    /// Frames with a wrong CRC.
    pub crc_errors: u64,
    /// Frames with a bad length or kind, or a kind the host does not expect.
    pub malformed: u64,
    /// Status frames whose sequence went backwards or repeated, or that acknowledged a
    /// command never sent: rejected.
    pub out_of_sequence: u64,
    /// Status sequence numbers skipped (frames lost on the wire).
    pub lost: u64,
    /// Times the link went down for lack of a valid status.
    pub timeouts: u64,
    /// Successful reopenings of the port.
    pub reconnects: u64,
    /// Read or write errors (a write that could not finish within the status
    /// timeout counts here).
    pub io_errors: u64,
    /// Times the board's status sequence was taken up afresh without reopening the
    /// port (the board restarted).
    pub resyncs: u64,
}

/// What one [`SerialLink::poll`] brought.
#[derive(Debug, Default)]
pub struct Polled {
    /// The statuses that passed every check, in order.
    pub statuses: Vec<Status>,
    /// The board's sequence restarted before them (its encoder counts too).
    pub resynchronised: bool,
}

/// Consecutive status frames, each well formed and acknowledging a command sent, that
/// are out of sequence before the link takes their sequence as the board's new one: a
/// board that restarted without the port being reopened. A single repeated or
/// reordered frame stays rejected.
pub const RESYNC_AFTER: u32 = 3;

/// A status that passed every check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Status {
    /// The command it acknowledges.
    pub ack_sequence: u8,
    /// Left encoder count.
    pub left_ticks: i32,
    /// Right encoder count.
    pub right_ticks: i32,
    /// Faults.
    pub flags: StatusFlags,
}

/// Commands remembered for acknowledgement checks.
const SENT_WINDOW: usize = 64;

/// The link.
pub struct SerialLink {
    cfg: SerialLinkConfig,
    port: Option<SerialPort>,
    parser: Parser,
    next_sequence: u8,
    sent: VecDeque<u8>,
    last_status_sequence: Option<u8>,
    last_status_at: Option<Instant>,
    next_reconnect: Instant,
    down: bool,
    out_of_sequence_run: u32,
    /// What has been seen.
    pub counters: LinkCounters,
}

impl SerialLink {
    /// Opens the port; if that fails the link starts down and retries.
    pub fn new(cfg: SerialLinkConfig) -> Self {
        let port = SerialPort::open(&cfg.path, cfg.baud).ok();
        Self {
            cfg,
            port,
            parser: Parser::new(),
            next_sequence: 0,
            sent: VecDeque::new(),
            last_status_sequence: None,
            last_status_at: None,
            next_reconnect: Instant::now(),
            down: false,
            out_of_sequence_run: 0,
            counters: LinkCounters::default(),
        }
    }

    /// Whether a valid status arrived within the timeout.
    pub fn healthy(&self) -> bool {
        self.port.is_some()
            && self
                .last_status_at
                .is_some_and(|t| t.elapsed() <= Duration::from_millis(self.cfg.status_timeout_ms))
    }

    /// Sends wheel speed setpoints; returns the command's sequence number, or `None`
    /// if the port is closed or the write failed (the port is then closed).
    pub fn send(&mut self, left_mrad_s: i32, right_mrad_s: i32) -> Option<u8> {
        let port = self.port.as_mut()?;
        let sequence = self.next_sequence;
        let frame = Frame::WheelCommand {
            sequence,
            left_mrad_s,
            right_mrad_s,
        }
        .encode();
        let timeout = Duration::from_millis(self.cfg.status_timeout_ms);
        if port.write_all(&frame, timeout).is_err() {
            self.counters.io_errors += 1;
            self.port = None;
            return None;
        }
        self.next_sequence = self.next_sequence.wrapping_add(1);
        self.sent.push_back(sequence);
        if self.sent.len() > SENT_WINDOW {
            self.sent.pop_front();
        }
        self.counters.commands_sent += 1;
        Some(sequence)
    }

    /// Reads what has arrived (waiting at most `wait` for it) and returns the statuses
    /// that pass the checks; keeps the link's health and reconnects when due.
    pub fn poll(&mut self, wait: Duration) -> Polled {
        self.maintain();
        let mut out = Polled::default();
        let Some(port) = self.port.as_mut() else {
            return out;
        };
        let mut buf = [0u8; 512];
        match port.read_available(&mut buf, wait) {
            Ok(n) => self.parser.push(&buf[..n]),
            Err(_) => {
                self.counters.io_errors += 1;
                self.port = None;
                return out;
            }
        }
        while let Some(result) = self.parser.next_frame() {
            match result {
                Ok(Frame::Status {
                    sequence,
                    ack_sequence,
                    left_ticks,
                    right_ticks,
                    flags,
                }) => {
                    if !self.sent.contains(&ack_sequence) {
                        self.counters.out_of_sequence += 1;
                        continue;
                    }
                    if let Some(last) = self.last_status_sequence {
                        let step = sequence.wrapping_sub(last);
                        if step == 0 || step > 128 {
                            self.counters.out_of_sequence += 1;
                            self.out_of_sequence_run += 1;
                            if self.out_of_sequence_run < RESYNC_AFTER {
                                continue;
                            }
                            // The board restarted: take up its new sequence.
                            self.counters.resyncs += 1;
                            out.resynchronised = true;
                            out.statuses.clear();
                        } else {
                            self.counters.lost += u64::from(step - 1);
                        }
                    }
                    self.out_of_sequence_run = 0;
                    self.last_status_sequence = Some(sequence);
                    self.last_status_at = Some(Instant::now());
                    self.down = false;
                    self.counters.statuses_accepted += 1;
                    out.statuses.push(Status {
                        ack_sequence,
                        left_ticks,
                        right_ticks,
                        flags,
                    });
                }
                Ok(Frame::WheelCommand { .. })
                | Err(FrameError::BadLength { .. } | FrameError::UnknownKind(_)) => {
                    self.counters.malformed += 1
                }
                Err(FrameError::Crc) => self.counters.crc_errors += 1,
            }
        }
        out
    }

    /// Counts a timeout when the link goes down; reopens the port when it is closed,
    /// or has been silent for a reconnect interval beyond the timeout.
    fn maintain(&mut self) {
        let timeout = Duration::from_millis(self.cfg.status_timeout_ms);
        let silent = self.last_status_at.map_or(Duration::MAX, |t| t.elapsed());
        if !self.down && self.last_status_at.is_some() && silent > timeout {
            self.down = true;
            self.counters.timeouts += 1;
        }
        let stale =
            self.down && silent > timeout + Duration::from_millis(self.cfg.reconnect_interval_ms);
        if (self.port.is_none() || stale) && Instant::now() >= self.next_reconnect {
            self.next_reconnect =
                Instant::now() + Duration::from_millis(self.cfg.reconnect_interval_ms);
            self.port = None;
            if let Ok(p) = SerialPort::open(&self.cfg.path, self.cfg.baud) {
                self.port = Some(p);
                self.parser = Parser::new();
                // The board may have restarted: its sequence starts afresh.
                self.last_status_sequence = None;
                self.out_of_sequence_run = 0;
                self.counters.reconnects += 1;
            }
        }
    }
}
