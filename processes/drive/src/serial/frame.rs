//! The binary frame protocol between the drive process and the motor-controller board.
//!
//! Every frame, in either direction:
//!
//! | bytes | field |
//! |---|---|
//! | 2 | sync `0xA5 0x5A` |
//! | 1 | kind: `0x01` wheel command (host to board), `0x81` status (board to host) |
//! | 1 | sequence number, per direction, `+1` per frame, wrapping at 256 |
//! | 1 | payload length `N`, at most [`MAX_PAYLOAD`] |
//! | N | payload, little-endian |
//! | 2 | CRC-16/CCITT-FALSE (poly `0x1021`, init `0xFFFF`) of kind, sequence, length and payload, little-endian |
//!
//! Payloads:
//! - wheel command (8 bytes): left and right wheel speed setpoints, `i32` milliradians
//!   per second each;
//! - status (11 bytes): the sequence number of the last command the board applied
//!   (`u8`), the left and right encoder counts (`i32`, cumulative, wrapping), and fault
//!   flags (`u16`, [`StatusFlags`]).
//!
//! The board applies each command until the next; when none arrives for its own
//! watchdog period it stops the motors and sets [`StatusFlags::WATCHDOG`].
//! The parser resynchronises on the next sync word after any corrupted frame.

/// First sync byte.
pub const SYNC0: u8 = 0xA5;
/// Second sync byte.
pub const SYNC1: u8 = 0x5A;
/// Largest payload, bytes.
pub const MAX_PAYLOAD: usize = 32;
/// Kind of a wheel command.
pub const KIND_WHEEL_COMMAND: u8 = 0x01;
/// Kind of a status report.
pub const KIND_STATUS: u8 = 0x81;

/// CRC-16/CCITT-FALSE.
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// Fault flags of a status report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StatusFlags(pub u16);

impl StatusFlags {
    /// A motor or driver fault.
    pub const MOTOR_FAULT: u16 = 1 << 0;
    /// The emergency stop is pressed.
    pub const EMERGENCY_STOP: u16 = 1 << 1;
    /// The board's watchdog stopped the motors (no command in time).
    pub const WATCHDOG: u16 = 1 << 2;
    /// Over-current.
    pub const OVER_CURRENT: u16 = 1 << 3;

    /// Whether any flag that stops the robot is set.
    pub fn any_fault(self) -> bool {
        self.0 & (Self::MOTOR_FAULT | Self::EMERGENCY_STOP | Self::OVER_CURRENT) != 0
    }
}

/// A decoded frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// Host to board: wheel speed setpoints.
    WheelCommand {
        /// Sequence number.
        sequence: u8,
        /// Left wheel, mrad/s.
        left_mrad_s: i32,
        /// Right wheel, mrad/s.
        right_mrad_s: i32,
    },
    /// Board to host: encoders and faults.
    Status {
        /// Sequence number.
        sequence: u8,
        /// The last command the board applied.
        ack_sequence: u8,
        /// Left encoder count.
        left_ticks: i32,
        /// Right encoder count.
        right_ticks: i32,
        /// Faults.
        flags: StatusFlags,
    },
}

impl Frame {
    /// The frame's bytes on the wire.
    pub fn encode(&self) -> Vec<u8> {
        let (kind, sequence, payload): (u8, u8, Vec<u8>) = match *self {
            Frame::WheelCommand {
                sequence,
                left_mrad_s,
                right_mrad_s,
            } => (
                KIND_WHEEL_COMMAND,
                sequence,
                [left_mrad_s.to_le_bytes(), right_mrad_s.to_le_bytes()].concat(),
            ),
            Frame::Status {
                sequence,
                ack_sequence,
                left_ticks,
                right_ticks,
                flags,
            } => {
                let mut p = vec![ack_sequence];
                p.extend_from_slice(&left_ticks.to_le_bytes());
                p.extend_from_slice(&right_ticks.to_le_bytes());
                p.extend_from_slice(&flags.0.to_le_bytes());
                (KIND_STATUS, sequence, p)
            }
        };
        let mut out = vec![SYNC0, SYNC1, kind, sequence, payload.len() as u8];
        out.extend_from_slice(&payload);
        let crc = crc16(&out[2..]);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Decodes a checked body (kind, sequence, payload).
    fn from_body(kind: u8, sequence: u8, p: &[u8]) -> Result<Self, FrameError> {
        let i32_at = |i: usize| i32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
        match (kind, p.len()) {
            (KIND_WHEEL_COMMAND, 8) => Ok(Frame::WheelCommand {
                sequence,
                left_mrad_s: i32_at(0),
                right_mrad_s: i32_at(4),
            }),
            (KIND_STATUS, 11) => Ok(Frame::Status {
                sequence,
                ack_sequence: p[0],
                left_ticks: i32_at(1),
                right_ticks: i32_at(5),
                flags: StatusFlags(u16::from_le_bytes([p[9], p[10]])),
            }),
            (KIND_WHEEL_COMMAND | KIND_STATUS, n) => Err(FrameError::BadLength { kind, length: n }),
            _ => Err(FrameError::UnknownKind(kind)),
        }
    }

    /// The sequence number.
    pub fn sequence(&self) -> u8 {
        match *self {
            Frame::WheelCommand { sequence, .. } | Frame::Status { sequence, .. } => sequence,
        }
    }
}

/// Why bytes were not a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// The CRC did not match.
    Crc,
    /// A length beyond [`MAX_PAYLOAD`], or wrong for the kind.
    BadLength {
        /// The kind byte.
        kind: u8,
        /// The length byte.
        length: usize,
    },
    /// A kind this protocol does not have.
    UnknownKind(u8),
}

/// A streaming parser: push the bytes as they arrive, take frames and errors out.
#[derive(Debug, Default)]
pub struct Parser {
    buffer: Vec<u8>,
    /// Bytes dropped while searching for a sync word.
    pub skipped_bytes: u64,
}

impl Parser {
    /// An empty parser.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buffer.extend_from_slice(bytes);
        // A stream of garbage must not grow the buffer without bound.
        if self.buffer.len() > 64 * 1024 {
            let drop = self.buffer.len() - 1024;
            self.buffer.drain(..drop);
            self.skipped_bytes += drop as u64;
        }
    }

    /// The next complete frame, or the error of a corrupted one; `None` when more
    /// bytes are needed. After an error the parser resumes one byte past the bad
    /// frame's sync word.
    pub fn next_frame(&mut self) -> Option<Result<Frame, FrameError>> {
        let start = self.buffer.windows(2).position(|w| w == [SYNC0, SYNC1]);
        let Some(start) = start else {
            // Keep a trailing first sync byte: its partner may be on the way.
            let keep = usize::from(self.buffer.last() == Some(&SYNC0));
            let drop = self.buffer.len() - keep;
            self.skipped_bytes += drop as u64;
            self.buffer.drain(..drop);
            return None;
        };
        if start > 0 {
            self.skipped_bytes += start as u64;
            self.buffer.drain(..start);
        }
        if self.buffer.len() < 5 {
            return None;
        }
        let (kind, sequence, length) =
            (self.buffer[2], self.buffer[3], usize::from(self.buffer[4]));
        if length > MAX_PAYLOAD {
            self.buffer.drain(..1);
            self.skipped_bytes += 1;
            return Some(Err(FrameError::BadLength { kind, length }));
        }
        let total = 5 + length + 2;
        if self.buffer.len() < total {
            return None;
        }
        let crc = u16::from_le_bytes([self.buffer[total - 2], self.buffer[total - 1]]);
        if crc16(&self.buffer[2..total - 2]) != crc {
            self.buffer.drain(..1);
            self.skipped_bytes += 1;
            return Some(Err(FrameError::Crc));
        }
        let result = Frame::from_body(kind, sequence, &self.buffer[5..5 + length]);
        self.buffer.drain(..total);
        Some(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(seq: u8) -> Frame {
        Frame::Status {
            sequence: seq,
            ack_sequence: 7,
            left_ticks: -123_456,
            right_ticks: 789,
            flags: StatusFlags(StatusFlags::WATCHDOG),
        }
    }

    #[test]
    fn the_crc_is_ccitt_false() {
        assert_eq!(crc16(b"123456789"), 0x29B1);
    }

    #[test]
    fn frames_round_trip_through_the_parser_byte_by_byte() {
        let frames = [
            Frame::WheelCommand {
                sequence: 255,
                left_mrad_s: -5000,
                right_mrad_s: 12_345,
            },
            status(0),
        ];
        let mut p = Parser::new();
        let mut got = vec![];
        for f in &frames {
            for b in f.encode() {
                p.push(&[b]);
                while let Some(r) = p.next_frame() {
                    got.push(r.unwrap());
                }
            }
        }
        assert_eq!(got, frames);
    }

    #[test]
    fn a_corrupted_frame_is_rejected_and_the_next_one_is_found() {
        let mut bytes = vec![0x00, 0xA5, 0x13];
        let mut bad = status(1).encode();
        bad[7] ^= 0x40;
        bytes.extend_from_slice(&bad);
        bytes.extend_from_slice(&status(2).encode());
        let mut p = Parser::new();
        p.push(&bytes);
        assert_eq!(p.next_frame(), Some(Err(FrameError::Crc)));
        assert_eq!(p.next_frame(), Some(Ok(status(2))));
        assert_eq!(p.next_frame(), None);
        assert!(p.skipped_bytes >= 3);
    }

    #[test]
    fn wrong_lengths_and_kinds_are_errors() {
        let mut p = Parser::new();
        let mut f = vec![SYNC0, SYNC1, KIND_STATUS, 0, 3, 1, 2, 3];
        let crc = crc16(&f[2..]);
        f.extend_from_slice(&crc.to_le_bytes());
        p.push(&f);
        assert_eq!(
            p.next_frame(),
            Some(Err(FrameError::BadLength {
                kind: KIND_STATUS,
                length: 3
            }))
        );
        p.push(&[SYNC0, SYNC1, 0x01, 0, 200]);
        assert_eq!(
            p.next_frame(),
            Some(Err(FrameError::BadLength {
                kind: 1,
                length: 200
            }))
        );
    }
}
