//! CDR as ROS 2 stores it in a recording: the 4-byte encapsulation header
//! (`CDR_LE`, options 0), then the message, aligned from the end of the header.

use anyhow::{bail, Context, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// `CDR_LE`, options 0: what every ROS 2 writer on a little-endian host emits.
const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `CDR_BE`, options 0.
const CDR_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// `msg` as a recorded ROS 2 message.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(msg)
        .context("encode a message as CDR")?;
    let mut out = Vec::with_capacity(CDR_LE.len() + body.len());
    out.extend_from_slice(&CDR_LE);
    out.extend_from_slice(&body);
    Ok(out)
}

/// A recorded ROS 2 message, little- or big-endian. Bytes left over after the
/// message (beyond CDR's padding to 4) are an error: they mean another type.
pub fn decode<T: DeserializeOwned>(data: &[u8]) -> Result<T> {
    let Some((header, body)) = data.split_first_chunk::<4>() else {
        bail!("{} bytes, too short for a CDR message", data.len());
    };
    let (msg, used) = match *header {
        CDR_LE => cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body),
        CDR_BE => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body),
        other => bail!("encapsulation {other:02x?} is not plain CDR"),
    }
    .context("decode a CDR message")?;
    if body.len() - used >= 4 {
        bail!(
            "{} bytes follow the message: not the type expected",
            body.len() - used
        );
    }
    Ok(msg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use vs_ros2::messages::{Header, Time, Twist, TwistStamped};

    #[test]
    fn a_message_survives_and_starts_with_the_little_endian_header() {
        let m = TwistStamped {
            header: Header::new(Time::from_ns(12_345_678_901), "base_link"),
            twist: Twist::unicycle(0.25, -0.5),
        };
        let bytes = encode(&m).unwrap();
        assert_eq!(bytes[..4], CDR_LE);
        assert_eq!(decode::<TwistStamped>(&bytes).unwrap(), m);
    }

    #[test]
    fn a_short_foreign_or_longer_message_is_an_error() {
        let m = encode(&Twist::unicycle(1.0, 2.0)).unwrap();
        assert!(decode::<Twist>(&m[..2]).is_err());
        assert!(decode::<Twist>(&m[..20]).is_err());
        let mut xcdr2 = m.clone();
        xcdr2[1] = 0x07;
        assert!(decode::<Twist>(&xcdr2).is_err());
        let stamped = encode(&TwistStamped::default()).unwrap();
        assert!(
            decode::<Time>(&stamped).is_err(),
            "a Time does not fill a TwistStamped"
        );
    }
}
